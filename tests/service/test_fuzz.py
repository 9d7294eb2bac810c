"""A short fuzz of the whole API from its OpenAPI schema (schemathesis), and of the archives a
job may be sent as: no answer is a 500, the server stays up, and nothing of a refused archive
(or anything outside --data-dir) is written."""

import collections
import io
import json
import random
import tarfile
import time
import warnings
import zipfile
from pathlib import Path

import pytest

from ifrecon.examples import example_paths
from ifrecon.service.archive import ARCHIVES
from tests.cli.recordings import TOPICS, topics_toml
from tests.service.serving import TOKEN, Server

schemathesis = pytest.importorskip("schemathesis", reason="schemathesis (the dev extra) is "
                                   "not installed")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

AUTH = {"Authorization": f"Bearer {TOKEN}"}
COMPRESSION = {"zip": "zip", "gzip": "tar.gz", "bzip2": "tar.bz2", "xz": "tar.xz"}
ARCHIVE_TYPES = {media: next((v for k, v in COMPRESSION.items() if k in media), "tar")
                 for media in ARCHIVES}
"""The archive content types POST /v1/jobs takes (and the schema declares), and how an
archive of each is built (zip, or tar compressed so)."""
REFERENCE = Path(__file__).parents[1] / "io" / "data" / "lerobot-v3-reference"
POSES = {"position": {"feature": "observation.state", "names": ["x", "y", "z"]},
         "orientation": {"feature": "observation.state", "names": ["rx", "ry", "rz"],
                         "rotation": "rotvec"}}


def _tiny_csv():
    """The first 40 samples of a shipped example: a valid demonstration of 0.4 s."""
    lines = example_paths()[0].read_text().splitlines(keepends=True)
    header = next(k for k, line in enumerate(lines) if not line.startswith("#"))
    return "".join(lines[:header + 41]).encode()


def _tiny_bag(folder):
    """An MCAP bag (rosbags' writer) of one episode of 20 samples on TOPICS' topics: its
    bytes."""
    from tests.io.bags import BagWriter

    w = BagWriter("mcap")
    w.number(0.0, "/episode", "std_msgs/msg/String", "e0")
    for k in range(20):
        t = k * 0.01
        w.pose_stamped(t, "/tool_pose", t, [0.4, 0.0, 0.3 + 0.001 * k], [1.0, 0.0, 0.0, 0.0])
        w.number(t, "/gripper", "std_msgs/msg/Float64", 0.0)
        w.number(t, "/control_mode", "std_msgs/msg/Int32", 1)
    w.write(folder / "bag")
    return (folder / "bag" / "bag.mcap").read_bytes()


@pytest.fixture(scope="module")
def contents(tmp_path_factory):
    """Real files of every kind a job reads (a demonstration, a bag and its map, a LeRobot
    dataset written by lerobot, a scene) and junk, for the archives' members."""
    made = {"csv": _tiny_csv(), "map": topics_toml().encode(), "scene": b"obstacle = []\n",
            "dataset": {p.relative_to(REFERENCE).as_posix(): p.read_bytes()
                        for p in sorted(REFERENCE.rglob("*")) if p.is_file()},
            "junk": [b"", b"not a demonstration\n", b"\x00" * 64, b"pose = [\n"]}
    try:
        made["bag"] = _tiny_bag(tmp_path_factory.mktemp("bag"))
    except ImportError:  # rosbags is the bags extra: its jobs are then drawn without a bag
        made["bag"] = b"an MCAP file's place"
    return made


# Choices are drawn from a Random: hypothesis' own draws favour the ends of each list, which
# made nearly every job one refused for its options before its archive was opened. A
# failure's assertion says the query and the members.
HOSTILE = ["../up.csv", "/abs.csv", "study/../../x.csv", "C:/win.csv", "a\\..\\..\\b.csv",
           "", ".", "./", "study/", "study//a.csv", "ü/ß.csv", "x" * 300, "a\x00b.csv",
           "study/a.csv", "study/run.mcap", "study/topics.toml", "study/scene.toml"]
TAR_TYPES = [tarfile.REGTYPE, tarfile.REGTYPE, tarfile.DIRTYPE, tarfile.SYMTYPE,
             tarfile.LNKTYPE, tarfile.FIFOTYPE, tarfile.CHRTYPE]
SPOILT = {"kind": ["sort", ""], "robot": ["nope", ""], "format": ["zip"], "epsilon": ["-1", "nan"],
          "topics": ["{bad", json.dumps({"pose": 5}), "run.mcap", "missing.toml",
                     json.dumps(TOPICS | {"interface": "/etc/hostname"})],
          "features": ["{}", "topics.toml", json.dumps({"position": 3})],
          "scene": ["scene.toml", "../scene.toml", "{x", '{"obstacles": [{"type": "mesh"}]}'],
          "interface": ["/etc/hostname", "joystick"]}


def request(rng, contents):
    """A job's query and its archive's members ``(name, bytes, tar type, link target)``.

    Mostly a job the server takes — demonstrations, a bag with its map (in the archive or
    inline), or a LeRobot dataset with its map — then more than half of them spoilt in one
    to three ways: an option wrong, a hostile member added (climbing out, a link, a
    device, a name repeated or too long), a file's bytes replaced by junk or cut short.
    """
    which = rng.choice([None, "topics", "features"])
    kind = rng.choice(["check", "reconstruct", "export"])
    query = {"kind": kind}
    if kind != "reconstruct" or rng.random() < 0.5:
        query["robot"] = "xarm7"
    if kind == "export":
        query["format"] = rng.choice(["lerobot", "robomimic", "joint-csv"])
    top = rng.choice(["", "study/"])
    if which is None:
        files = [(f"{top}{n}.csv", contents["csv"]) for n in "ab"[:rng.randint(1, 2)]]
    elif which == "topics":
        files = [(f"{top}run.mcap", contents["bag"])]
        if rng.random() < 0.5:
            files.append((f"{top}topics.toml", contents["map"]))
            query["topics"] = "topics.toml"
        else:
            query["topics"] = json.dumps(TOPICS)
    else:
        files = [(f"{top}ds/{k}", v) for k, v in contents["dataset"].items()]
        query["features"] = json.dumps(POSES)
    members = [(n, d, tarfile.REGTYPE, "") for n, d in files]
    if rng.random() < 0.4:
        return query, members
    anything = [contents["csv"], contents["bag"], contents["map"], contents["scene"],
                *contents["junk"]]
    for _ in range(rng.randint(1, 3)):
        way = rng.randrange(4)
        if way == 0:
            key = rng.choice(sorted(SPOILT))
            query[key] = rng.choice(SPOILT[key])
        elif way == 1 or not members:
            members.append((rng.choice(HOSTILE), rng.choice(anything), rng.choice(TAR_TYPES),
                            rng.choice([*HOSTILE, "a.csv", "/etc/passwd"])))
        elif way == 2:
            k = rng.randrange(len(members))
            data = members[k][1]
            members[k] = (members[k][0], rng.choice([rng.randbytes(rng.randrange(300)),
                                                     data[:rng.randrange(len(data) + 1)]]),
                          *members[k][2:])
        else:
            members.append(("".join(chr(rng.randrange(1, 0x3000))
                                    for _ in range(rng.randrange(12))),
                            rng.choice(anything), rng.choice(TAR_TYPES), ""))
    return query, members


def archive(rng, members, kind):
    """The bytes of an archive of ``kind`` (zip, tar, tar.gz, tar.bz2, tar.xz) of
    ``members``; one in ten cut short."""
    buffer = io.BytesIO()
    if kind == "zip":
        with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as z:
            for name, data, type_, target in members:
                info = zipfile.ZipInfo(name or "_")
                if type_ == tarfile.SYMTYPE:
                    info.external_attr = 0o120777 << 16
                    data = target.encode()
                elif type_ == tarfile.DIRTYPE:
                    info = zipfile.ZipInfo((name or "_").rstrip("/") + "/")
                    data = b""
                with warnings.catch_warnings():  # a second member of a name: on purpose
                    warnings.simplefilter("ignore")
                    z.writestr(info, data)
    else:
        mode = {"tar.gz": "w:gz", "tar.bz2": "w:bz2", "tar.xz": "w:xz"}.get(kind, "w")
        with tarfile.open(fileobj=buffer, mode=mode) as t:
            for name, data, type_, target in members:
                info = tarfile.TarInfo(name)
                info.type, info.linkname = type_, target
                try:
                    if type_ == tarfile.REGTYPE:
                        info.size = len(data)
                        t.addfile(info, io.BytesIO(data))
                    else:
                        t.addfile(info)
                except (ValueError, tarfile.TarError, UnicodeError):
                    pass  # a name tarfile cannot store: that member left out
    raw = buffer.getvalue()
    if rng.random() < 0.1:
        raw = raw[:rng.randrange(len(raw) + 1)]
    return raw


@st.composite
def archives(draw, contents, kind):
    """An archive of :func:`request`'s members, as a hypothesis strategy (schemathesis' for
    the archive content types)."""
    rng = draw(st.randoms(use_true_random=True))
    return archive(rng, request(rng, contents)[1], kind)


@pytest.fixture(scope="module")
def fuzzed(tmp_path_factory):
    """A server with --data-dir and small archive limits; what lies beside its folder."""
    data = tmp_path_factory.mktemp("fuzzed").resolve()
    (data / "demos").mkdir()
    (data / "demos" / "a.csv").write_bytes(_tiny_csv())
    server = Server("--data-dir", str(data), "--max-extract-mb", "1", "--max-members", "20",
                    "--time-limit", "30")
    server.data = data
    server.beside = sorted(data.parent.iterdir())
    yield server
    server.stop()


def _still_serving(server):
    assert server.proc.poll() is None, "the server exited"
    assert server.client.get("/healthz").status_code == 200
    assert server.client.get("/readyz").status_code in (200, 503)  # 503: a worker warming


def _uploads_belong_to_jobs(server):
    """Every folder under uploads/ is a job's: nothing of a refused archive was kept."""
    folder = server.data / "uploads"
    jobs = [j["path"] for j in server.client.get("/v1/jobs").json()["jobs"]]
    for upload in (sorted(folder.iterdir()) if folder.is_dir() else []):
        name = f"uploads/{upload.name}"
        assert any(p == name or p.startswith(f"{name}/") for p in jobs), upload
    assert sorted(server.data.parent.iterdir()) == server.beside  # nothing written outside


@pytest.fixture(scope="module")
def media_types(contents):
    """The archive content types registered with schemathesis (its strategies for them)."""
    for media, kind in ARCHIVE_TYPES.items():
        schemathesis.openapi.media_type(media, archives(contents, kind))
    return ARCHIVE_TYPES


def _fuzz_schema(server):
    # schemathesis' own pytest plugin (from_fixture) fails on pytest 9 ('_nodeid'): its
    # strategies are driven by hypothesis directly, a few examples an operation
    api = schemathesis.openapi.from_url(f"{server.url}/openapi.json")
    operations = [result.ok() for result in api.get_all_operations()]
    assert {"POST /v1/check", "POST /v1/reconstruct", "POST /v1/jobs"} <= {
        op.label for op in operations}
    for operation in operations:
        @given(case=operation.as_strategy())
        @settings(max_examples=5, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        def answered(case):
            response = case.call(headers=AUTH, timeout=60)
            assert response.status_code < 500, (case.method, case.path, case.body,
                                                response.text[:500])
        answered()


def test_no_request_the_schema_allows_or_breaks_is_answered_with_a_server_error(served):
    _fuzz_schema(served)
    _still_serving(served)


def test_every_request_content_type_the_schema_declares_is_fuzzed(served, media_types):
    declared = set()
    for methods in served.client.get("/openapi.json").json()["paths"].values():
        for operation in methods.values():
            declared |= set(operation.get("requestBody", {}).get("content", {}))
    # JSON, CSV text and binary NPZ are schemathesis' own; the archives are ours
    assert declared - {"application/json", "text/csv", "application/octet-stream"} == set(
        media_types)


def test_no_archive_job_the_schema_allows_is_answered_with_a_server_error(fuzzed,
                                                                          media_types):
    _fuzz_schema(fuzzed)
    _still_serving(fuzzed)
    _uploads_belong_to_jobs(fuzzed)


def test_no_archive_of_recordings_or_hostile_members_is_a_server_error(fuzzed, contents):
    rng = random.Random(19)
    answers = collections.Counter()
    for _ in range(80):
        media = rng.choice(sorted(ARCHIVE_TYPES))
        built = ARCHIVE_TYPES[media] if rng.random() < 0.9 else rng.choice(["zip", "tar"])
        query, members = request(rng, contents)
        r = fuzzed.client.post("/v1/jobs", params=query, content=archive(rng, members, built),
                               headers={"content-type": media})
        said = (media, built, query, [(m[0][:40], m[2]) for m in members], r.text[:500])
        assert r.status_code in (202, 403, 404, 413, 422), said
        if r.status_code != 202:
            assert str(fuzzed.data) not in r.json()["detail"], said  # its place unsaid
            assert "uploads/" not in r.json()["detail"], said  # an archive's files by name
        answers[r.status_code] += 1
    assert answers[202] >= 20 and answers[422] >= 20, answers  # both taken and refused
    _still_serving(fuzzed)
    _uploads_belong_to_jobs(fuzzed)
    for job in _finished(fuzzed):  # the jobs taken: their files done or failed, each named
        assert "internal error" not in (job["message"] or ""), job
        for entry in fuzzed.client.get(f"/v1/jobs/{job['id']}/results").json()["results"]:
            assert "internal error" not in (entry["error"] or ""), (job, entry)


def _finished(server, seconds=300):
    """Every job of ``server``, once none is queued or running."""
    for _ in range(seconds * 10):
        jobs = server.client.get("/v1/jobs").json()["jobs"]
        if all(j["status"] not in ("queued", "running") for j in jobs):
            return jobs
        time.sleep(0.1)
    raise AssertionError([j for j in jobs if j["status"] in ("queued", "running")])

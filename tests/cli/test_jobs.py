"""`--jobs`: a folder checked in worker processes gives what a serial run gives, byte for byte;
a bad file among them is reported and the rest are done."""

import json

import pytest

from ifrecon import save
from ifrecon.cli import main
from ifrecon.cli.common import SMALL_BATCH_BYTES, jobs_for, usable_cores
from ifrecon.io.atomic import MARKER
from tests.helpers import simulated


@pytest.fixture(scope="module")
def folder(tmp_path_factory, xarm):
    root = tmp_path_factory.mktemp("demos")
    for k, task in enumerate(("pour", "stir", "peg-in-hole", "cut-food")):
        demo, _, _ = simulated(task, "sip-puff", xarm.name, k)
        save(demo.with_(joints=None), root / f"{k}_{task}.csv")
    return root


def _check(folder, tmp_path, jobs, capsys, name, *more):
    out = tmp_path / name
    code = main(["check", str(folder), "--robot", "xarm7", "--json", "--jobs", str(jobs),
                 "--write-joints", str(out), *more])
    return code, json.loads(capsys.readouterr().out), out


def _same_runs(serial, parallel):
    assert serial[0] == parallel[0]
    assert serial[1] == parallel[1] and len(serial[1]) == 4
    names = sorted(p.name for p in serial[2].glob("*.csv"))
    assert names == sorted(p.name for p in parallel[2].glob("*.csv")) and len(names) == 4
    for n in names:
        assert (serial[2] / n).read_bytes() == (parallel[2] / n).read_bytes()


def test_workers_give_the_serial_runs_reports_and_files(folder, tmp_path, capsys):
    _same_runs(_check(folder, tmp_path, 1, capsys, "serial"),
               _check(folder, tmp_path, 2, capsys, "parallel"))


def test_ray_tasks_give_the_serial_runs_reports_and_files(folder, tmp_path, capsys,
                                                          ray_local):
    _same_runs(_check(folder, tmp_path, 1, capsys, "serial"),
               _check(folder, tmp_path, 2, capsys, "ray", "--executor", "ray"))


def test_a_bad_file_among_them_is_reported_and_the_rest_checked(folder, tmp_path, capsys):
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    for f in folder.glob("*.csv"):
        (mixed / f.name).write_bytes(f.read_bytes())
    (mixed / "2_bad.csv").write_text("time,x\n0,1\n")
    code = main(["check", str(mixed), "--robot", "xarm7", "--json", "--jobs", "2"])
    data = json.loads(capsys.readouterr().out)
    assert code == 2
    assert sum("verdict" in d for d in data) == 4
    (bad,) = [d for d in data if "error" in d]
    assert bad["input"].endswith("2_bad.csv") and bad["kind"] == "bad-input"


def test_a_bad_file_among_ray_tasks_is_reported_and_the_rest_lifted(folder, tmp_path, capsys,
                                                                     ray_local):
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    for f in folder.glob("*.csv"):
        (mixed / f.name).write_bytes(f.read_bytes())
    (mixed / "2_bad.csv").write_text("time,x\n0,1\n")
    out = tmp_path / "lifted"
    code = main(["reconstruct", str(mixed), "-o", str(out), "--json", "--executor", "ray"])
    data = json.loads(capsys.readouterr().out)
    assert code == 2
    (bad,) = [d for d in data if "error" in d]
    assert bad["input"].endswith("2_bad.csv") and bad["kind"] == "bad-input"
    assert sorted(p.name for p in out.glob("*.csv")) == sorted(p.name for p in
                                                               folder.glob("*.csv"))


def test_small_batches_run_in_this_process_and_large_ones_on_every_core(tmp_path):
    class Args:
        jobs = None
        executor = "processes"
    small = [tmp_path / "a.csv", tmp_path / "b.csv"]
    for f in small:
        f.write_bytes(b"x" * 10)
    assert jobs_for(Args(), small) == 1
    big = [tmp_path / "c.csv", tmp_path / "d.csv"]
    for f in big:
        f.write_bytes(b"x" * SMALL_BATCH_BYTES)
    assert jobs_for(Args(), big) == min(usable_cores(), 2)
    Args.jobs = 1
    assert jobs_for(Args(), big) == 1


def test_reconstruct_in_workers_writes_what_a_serial_run_writes(folder, tmp_path, capsys):
    outs = []
    for jobs in (1, 2):
        out = tmp_path / f"lifted{jobs}"
        assert main(["reconstruct", str(folder), "-o", str(out), "--robot", "xarm7",
                     "--json", "--jobs", str(jobs)]) in (0, 3)
        outs.append((out, json.loads(capsys.readouterr().out)))
    (a, ja), (b, jb) = outs
    strip = [{k: v for k, v in d.items() if k != "output"} for d in ja]
    assert strip == [{k: v for k, v in d.items() if k != "output"} for d in jb]
    names = sorted(p.name for p in a.glob("*.csv"))
    assert len(names) == 4 and names == sorted(p.name for p in b.glob("*.csv"))
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes()


@pytest.mark.parametrize("fmt,name", [("robomimic", "data.hdf5"), ("lerobot", "ds")])
def test_export_in_workers_writes_what_a_serial_run_writes(folder, tmp_path, capsys, fmt,
                                                           name):
    outs = []
    for jobs in (1, 2):
        out = tmp_path / str(jobs) / name
        out.parent.mkdir()
        assert main(["export", str(folder), "--format", fmt, "--lift", "paper",
                     "-o", str(out), "--jobs", str(jobs)]) == 0
        capsys.readouterr()
        outs.append(out)
    # every file but the ownership manifest, which records when each file was written
    files = [sorted(p.relative_to(o) for p in ([o] if o.is_file() else o.rglob("*"))
                    if p.is_file() and p.name != MARKER) for o in outs]
    assert files[0] == files[1] and files[0]
    for rel in files[0]:
        a, b = (outs[0] / rel, outs[1] / rel) if outs[0].is_dir() else (outs[0], outs[1])
        assert a.read_bytes() == b.read_bytes(), rel


class _Terminal:
    """A stderr that says it is a terminal, keeping what is written to it."""

    def __init__(self):
        import io

        self.text = io.StringIO()

    def write(self, s):
        return self.text.write(s)

    def flush(self):
        pass

    def isatty(self):
        return True


@pytest.mark.parametrize("jobs", [1, 2])
def test_the_progress_bar_shows_the_failed_files_beside_those_done(folder, tmp_path,
                                                                  monkeypatch, capsys, jobs):
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    for f in sorted(folder.glob("*.csv"))[:2]:
        (mixed / f.name).write_bytes(f.read_bytes())
    (mixed / "2_bad.csv").write_text("time,x\n0,1\n")
    terminal = _Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    assert main(["check", str(mixed), "--robot", "xarm7", "--no-search", "--jobs",
                 str(jobs)]) == 2
    # the finished bar (drawn once or twice, as tqdm's refresh timing falls)
    bars = [line for line in terminal.text.getvalue().split("\r") if "3/3" in line]
    assert bars and "1 failed" in bars[-1], terminal.text.getvalue()


@pytest.mark.slow
def test_simulate_in_workers_writes_the_serial_runs_files(tmp_path, capsys):
    def run(jobs):
        out = tmp_path / f"jobs{jobs}"
        assert main(["simulate", "--task", "peg-in-hole", "-n", "3", "--seed", "4",
                     "--keep-failures", "--json", "-o", str(out), "--jobs", jobs]) == 0
        report = json.loads(capsys.readouterr().out)
        files = {p.name: p.read_bytes() for p in out.iterdir() if p.name != MARKER}
        return {k: v for k, v in report.items() if k not in ("output", "scene")}, files

    serial, parallel = run("1"), run("2")
    assert serial == parallel
    assert sum(a["success"] for a in serial[0]["attempts"]) == 3

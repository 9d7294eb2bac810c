"""`--jobs` over the episodes of one recording: a real MCAP bag written by rosbags with several
episodes, and a LeRobot dataset, checked and lifted in worker processes, give what one job
gives, byte for byte; an episode that fails is reported and the rest are written."""

import json

import pytest

pytest.importorskip("rosbags", reason="the bags extra (rosbags) is not installed")
pytest.importorskip("pyarrow", reason="the learn extra (pyarrow) is not installed")

from ifrecon.cli import main
from ifrecon.io.atomic import MARKER
from tests.cli.recordings import short_demos, topics_toml, write_bag
from tests.io.lerobot_datasets import MAP, write_dataset


@pytest.fixture(scope="module")
def demos(xarm):
    return short_demos(xarm)


@pytest.fixture(scope="module")
def bag(tmp_path_factory, demos):
    """Four episodes, one after the other, with an episode topic between them."""
    root = tmp_path_factory.mktemp("bag")
    (root / "map.toml").write_text(topics_toml())
    return write_bag(root / "four", demos), root / "map.toml"


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, demos):
    root = tmp_path_factory.mktemp("lerobot")
    write_dataset(root / "ds", demos)
    (root / "features.toml").write_text(MAP + "interface = 'sip-puff'\n")
    return root / "ds", root / "features.toml"


def _files(folder):
    """Every file ifrecon wrote under ``folder`` (not its ownership marker, which holds
    the files' modification times), by path."""
    return {p.relative_to(folder).as_posix(): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file() and p.name != MARKER}


def _run(capsys, *argv):
    code = main(list(argv))
    return code, json.loads(capsys.readouterr().out)


@pytest.mark.slow
def test_a_bags_episodes_check_in_workers_as_in_one(bag, capsys):
    path, topics = bag
    serial = _run(capsys, "check", str(path), "--robot", "xarm7", "--topics", str(topics),
                  "--json", "--jobs", "1")
    parallel = _run(capsys, "check", str(path), "--robot", "xarm7", "--topics", str(topics),
                    "--json", "--jobs", "2")
    assert serial == parallel
    assert [d["samples"] for d in serial[1]] == [300, 300, 300, 300]


@pytest.mark.slow
def test_a_bags_episodes_check_as_ray_tasks_as_in_one_process(bag, capsys, ray_local):
    path, topics = bag
    serial = _run(capsys, "check", str(path), "--robot", "xarm7", "--topics", str(topics),
                  "--json", "--jobs", "1")
    assert serial == _run(capsys, "check", str(path), "--robot", "xarm7", "--topics",
                          str(topics), "--json", "--jobs", "2", "--executor", "ray")


@pytest.mark.slow
@pytest.mark.parametrize("robot", [[], ["--robot", "xarm7"]], ids=["paper", "kinematic"])
def test_a_bags_episodes_lift_in_workers_to_the_same_files(bag, tmp_path, capsys, robot):
    path, topics = bag
    runs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}"
        code, data = _run(capsys, "reconstruct", str(path), "-o", str(out), "--topics",
                          str(topics), "--json", "--jobs", jobs, *robot)
        runs.append((code, [{k: v for k, v in d.items() if k != "output"} for d in data],
                     _files(out)))
    assert runs[0] == runs[1]
    assert [n for n in runs[0][2] if n.endswith(".csv")] == [f"episode_{k:03d}.csv"
                                                             for k in range(4)]


@pytest.mark.slow
def test_a_datasets_episodes_lift_in_workers_to_the_same_dataset(dataset, tmp_path, capsys):
    root, features = dataset
    runs = []
    for jobs in ("1", "2"):
        out = tmp_path / f"jobs{jobs}"
        code, data = _run(capsys, "reconstruct", str(root), "-o", str(out), "--features",
                          str(features), "--json", "--jobs", jobs)
        runs.append((code, [{k: v for k, v in d.items() if k != "output"} for d in data],
                     _files(out)))
    assert runs[0] == runs[1] and len(runs[0][1]) == 4
    serial = _run(capsys, "check", str(root), "--robot", "xarm7", "--features",
                  str(features), "--json", "--jobs", "1")
    assert serial == _run(capsys, "check", str(root), "--robot", "xarm7", "--features",
                          str(features), "--json", "--jobs", "2")


@pytest.fixture
def episode_two_fails(monkeypatch):
    """The lift of the bag's episode 2 raises bad input (the forked workers inherit it)."""
    import ifrecon.cli.reconstruct as command
    from ifrecon.exceptions import BadInput

    lift = command.reconstruct

    def failing(demo, **options):
        if demo.source.endswith("#episode2"):
            raise BadInput(f"{demo.source}: a bad episode")
        return lift(demo, **options)

    monkeypatch.setattr(command, "reconstruct", failing)


@pytest.mark.slow
def test_a_failing_episode_is_reported_and_the_others_written(bag, tmp_path, capsys,
                                                              episode_two_fails):
    path, topics = bag
    out = tmp_path / "lifted"
    assert main(["reconstruct", str(path), "-o", str(out), "--topics", str(topics),
                 "--json", "--jobs", "2"]) == 2
    printed = capsys.readouterr()
    data = json.loads(printed.out)
    assert sorted(p.name for p in out.glob("*.csv")) == [
        "episode_000.csv", "episode_001.csv", "episode_003.csv"]
    assert data[-1] == {"input": f"{path}#episode2", "error": f"{path}#episode2: a bad "
                        "episode", "kind": "bad-input"}
    assert "3 of 4 episodes done; 1 bad" in printed.err


@pytest.mark.slow
def test_a_failing_episode_of_one_file_out_writes_nothing(dataset, tmp_path, capsys,
                                                          monkeypatch):
    import ifrecon.cli.reconstruct as command
    from ifrecon.exceptions import BadInput

    def failing(demo, **options):
        raise BadInput(f"{demo.source}: a bad episode")

    monkeypatch.setattr(command, "reconstruct", failing)
    root, features = dataset
    out = tmp_path / "lifted"
    assert main(["reconstruct", str(root), "-o", str(out), "--features", str(features),
                 "--jobs", "2"]) == 2
    assert "#episode0: a bad episode" in capsys.readouterr().err
    assert not out.exists()


def test_a_failing_episode_of_a_dataset_out_leaves_neither_output_nor_parts(
        dataset, tmp_path, capsys, episode_two_fails):
    # the workers have written the other episodes' parts into the stage: it goes, whole
    root, features = dataset
    out = tmp_path / "lifted"
    assert main(["reconstruct", str(root), "-o", str(out), "--features", str(features),
                 "--jobs", "2"]) == 2
    assert "#episode2: a bad episode" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == []

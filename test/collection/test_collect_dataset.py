"""Sharded, resumable collections (collect_dataset, make_demos): one bag, the same content however collected."""

from __future__ import annotations

import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sas_ros.data.bag import read_metadata
from sas_ros.collection.collect import CollectConfig, collect
from sas_ros.collection.dataset import (
    PROVENANCE_FILE,
    DatasetSummary,
    collect_dataset,
    dataset_name,
    default_data_dir,
    plan_shards,
)
from sas_ros.data.reader import load_demonstrations
from sas_ros.errors import BagError, ConfigError
from sas_ros.tools import make_demos

UMAZE = CollectConfig(env_id="PointMaze_UMaze-v3", transitions=600, noise=0.1, seed=4)
SHARD = 150


class Stop(Exception):  # noqa: N818 - stands for an interruption
    pass


def content(path: Path) -> tuple[str, list[dict[str, object]]]:
    return load_demonstrations(path).content_hash(), read_metadata(path)["episodes"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, DatasetSummary]:
    """UMAZE collected in one uninterrupted run of one worker."""
    path = tmp_path_factory.mktemp("reference") / "umaze"
    return path, collect_dataset(UMAZE, path, workers=1, shard_size=SHARD)


def test_reference_is_one_bag_of_whole_episode_shards(reference: tuple[Path, DatasetSummary]) -> None:
    path, summary = reference
    assert summary.complete and summary.shards == summary.shards_total == 4
    assert summary.transitions >= 600 and summary.episodes > 4
    demos = load_demonstrations(path)
    assert (len(demos.episodes), demos.num_transitions) == (summary.episodes, summary.transitions)
    assert sorted(p.name for p in path.iterdir()) == [
        ".lock", "metadata.yaml", PROVENANCE_FILE, *[f"shard_{k:05d}.mcap.zstd" for k in range(4)]]
    # the transition target: each shard stops at the first episode that reaches its quota
    manifest = read_metadata(path)["dataset"]
    episodes = read_metadata(path)["episodes"]
    for shard in manifest["shards"]:
        rows = episodes[shard["first_episode_row"] : shard["first_episode_row"] + shard["episodes"]]
        steps = [e["steps"] for e in rows]
        assert sum(steps) == shard["transitions"] >= SHARD > sum(steps[:-1])
    assert [e["success"] for e in episodes] == [e.success for e in demos.episodes]


def test_worker_count_does_not_change_the_content(tmp_path: Path, reference: tuple[Path, DatasetSummary]) -> None:
    summary = collect_dataset(UMAZE, tmp_path / "two", workers=2, shard_size=SHARD)
    assert (summary.episodes, summary.transitions) == (reference[1].episodes, reference[1].transitions)
    assert content(tmp_path / "two") == content(reference[0])
    assert read_metadata(tmp_path / "two")["dataset"]["sessions"][0]["workers"] == 2


@pytest.mark.parametrize("workers", [1, 2])
def test_an_interrupted_collection_resumes_where_it_stopped(
    tmp_path: Path, reference: tuple[Path, DatasetSummary], workers: int,
) -> None:
    path = tmp_path / "resumed"

    def interrupt(summary: DatasetSummary) -> None:
        if summary.shards >= 2:
            raise Stop

    with pytest.raises(Stop):
        collect_dataset(UMAZE, path, workers=workers, shard_size=SHARD, progress=interrupt)
    manifest = read_metadata(path)["dataset"]
    assert not manifest["complete"]
    done = [s["index"] for s in manifest["shards"]]
    assert 2 <= len(done) < 4
    assert not (path / ".incomplete").exists()
    assert load_demonstrations(path).num_transitions == manifest["counts"]["transitions"]  # readable meanwhile

    # a crash between moving a shard's file in and listing it, and a worker's half-written bag
    (path / "shard_00003.mcap.zstd").write_bytes(b"partial")
    (path / ".incomplete" / "shard_00002").mkdir(parents=True)
    started: list[int] = []
    resumed = collect_dataset(UMAZE, path, workers=workers, shard_size=SHARD,
                              progress=lambda summary: started.append(summary.transitions))
    assert started[0] == manifest["counts"]["transitions"]  # the bar starts where it stopped
    assert resumed.complete and resumed.collected_shards == 4 - len(done)
    assert content(path) == content(reference[0])
    sessions = read_metadata(path)["dataset"]["sessions"]
    assert [s["shards"] for s in sessions] == [len(done), 4 - len(done)]
    assert resumed.seconds == pytest.approx(sum(s["wall_seconds"] for s in sessions), abs=0.01)
    assert collect_dataset(UMAZE, path, workers=workers, shard_size=SHARD).collected_shards == 0


def test_a_killed_make_demos_resumes(tmp_path: Path, reference: tuple[Path, DatasetSummary]) -> None:
    out = tmp_path / "killed"
    args = ["--env", UMAZE.env_id, "--transitions", "600", "--shard-size", str(SHARD), "--noise", "0.1",
            "--seed", "4", "--workers", "2", "--out", str(out)]
    code = f"import sys; from sas_ros.tools.make_demos import main; sys.exit(main({args!r}))"
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # noqa: S603
    deadline = time.monotonic() + 60
    while not (out / "metadata.yaml").exists() and child.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.kill(child.pid, signal.SIGKILL)  # no cleanup at all: the workers die with it (PR_SET_PDEATHSIG)
    child.wait(timeout=10)
    kept = read_metadata(out)["dataset"]["counts"]["shards"]
    assert kept >= 1
    summary = collect_dataset(UMAZE, out, workers=2, shard_size=SHARD)
    assert summary.collected_shards == 4 - kept
    assert content(out) == content(reference[0])


def test_a_new_amount_keeps_the_shards_both_plans_share(tmp_path: Path, reference: tuple[Path, DatasetSummary]) -> None:
    path = tmp_path / "grown"
    first = collect_dataset(CollectConfig(**{**vars(UMAZE), "transitions": 300}), path, workers=1, shard_size=SHARD)
    assert first.shards == 2
    grown = collect_dataset(UMAZE, path, workers=1, shard_size=SHARD)
    assert grown.collected_shards == 2
    assert content(path) == content(reference[0])
    # a smaller last shard is another shard: collected again
    small = collect_dataset(CollectConfig(**{**vars(UMAZE), "transitions": 500}), path, workers=1, shard_size=SHARD)
    assert (small.shards, small.collected_shards) == (4, 1)
    assert read_metadata(path)["dataset"]["target"] == {"transitions": 500}
    assert sorted(p.name for p in path.glob("shard_*")) == [f"shard_{k:05d}.mcap.zstd" for k in range(4)]


def test_provenance(reference: tuple[Path, DatasetSummary]) -> None:
    path, summary = reference
    provenance = json.loads((path / PROVENANCE_FILE).read_text())
    meta = read_metadata(path)
    assert {k: v for k, v in provenance.items() if k != "dataset"} == {
        k: v for k, v in meta.items() if k not in ("episodes", "dataset")}
    assert [s["files"] for s in provenance["dataset"]["shards"]] == [
        s["part"]["relative_file_paths"] for s in meta["dataset"]["shards"]]
    assert provenance["env_id"] == "PointMaze_UMaze-v3"
    assert provenance["expert"] == {"type": "point_pd", "kp": 10.0, "kd": 1.0, "noise": 0.1, "switch_radius": 0.35}
    dataset = provenance["dataset"]
    assert dataset["settings"] == {
        "env_id": "PointMaze_UMaze-v3", "mode": "diverse", "noise": 0.1, "seed": 4, "max_episode_steps": 300,
        "contact_forces": False, "storage": "mcap", "compression": "zstd", "shard_kind": "transitions",
        "shard_size": SHARD,
    }
    assert dataset["target"] == {"transitions": 600}
    assert dataset["complete"] is True
    assert dataset["counts"] == {"shards": 4, "episodes": summary.episodes, "transitions": summary.transitions,
                                 "successes": summary.successes, "success_rate": summary.success_rate}
    assert dataset["wall_seconds"] == pytest.approx(summary.seconds, abs=0.01) and summary.seconds > 0
    (session,) = dataset["sessions"]
    assert len(session["git_commit"]) == 40 and isinstance(session["git_uncommitted"], list)
    assert session["software"]["gymnasium"] and session["software"]["mujoco"]
    assert session["cpu"] and session["workers"] == 1
    assert [s["git_commit"] for s in dataset["shards"]] == [session["git_commit"]] * 4


def test_shard_zero_is_what_a_single_bag_collection_draws(tmp_path: Path) -> None:
    config = CollectConfig(env_id="PointMaze_UMaze-v3", episodes=3, noise=0.1, seed=7)
    collect(config, tmp_path / "bag")
    collect_dataset(config, tmp_path / "dataset", workers=1)
    assert content(tmp_path / "dataset") == content(tmp_path / "bag")


def test_plans_keep_time_and_episode_numbers_apart() -> None:
    plans = plan_shards(CollectConfig(transitions=1_000_001), 50_000, 700)
    assert len(plans) == 21 and (plans[-1].kind, plans[-1].quota) == ("transitions", 1)
    assert plans[1].first_step == 50_700 and plans[1].first_episode == 50_000
    plans = plan_shards(CollectConfig(episodes=250), 100, 600)
    assert [(p.quota, p.first_step, p.first_episode) for p in plans] == [(100, 0, 0), (100, 60_001, 100),
                                                                        (50, 120_002, 200)]


def test_refusals(tmp_path: Path, reference: tuple[Path, DatasetSummary]) -> None:
    with pytest.raises(ConfigError, match=r"holds a collection with noise=0\.1; this one asks noise=0\.2"):
        collect_dataset(CollectConfig(**{**vars(UMAZE), "noise": 0.2}), reference[0], shard_size=SHARD)
    with pytest.raises(ConfigError, match="shard_size=150.*shard_size=100"):
        collect_dataset(UMAZE, reference[0], shard_size=100)
    bag = tmp_path / "bag"
    collect(CollectConfig(env_id="PointMaze_UMaze-v3", episodes=1), bag)
    with pytest.raises(BagError, match="it is a bag, not a collection"):
        collect_dataset(UMAZE, bag)
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(BagError, match=r"it holds \['notes.txt'\] but no collection"):
        collect_dataset(UMAZE, tmp_path / "other")
    with (reference[0] / ".lock").open("w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(BagError, match="another collection is writing it"):
            collect_dataset(UMAZE, reference[0], shard_size=SHARD)
    with pytest.raises(ConfigError, match="transitions must be >= 1"):
        CollectConfig(transitions=0)


def test_default_folder(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("SAS_ROS_DATA", raising=False)
    assert default_data_dir() == Path("data")
    monkeypatch.setenv("SAS_ROS_DATA", str(tmp_path))
    assert default_data_dir() == tmp_path
    assert dataset_name(CollectConfig(env_id="AntMaze_UMaze-v5", noise=0.1)) == "AntMaze_UMaze-v5_diverse_noise0.1_seed0"
    assert dataset_name(CollectConfig(env_id="AntMaze_UMaze-v5", contact_forces=True, max_episode_steps=50)) == (
        "AntMaze_UMaze-v5_diverse_noise0_seed0_cfrc_T50")


def test_ant_observation_is_d4rls_unless_asked(tmp_path: Path) -> None:
    assert CollectConfig().contact_forces is False
    ant = CollectConfig(env_id="AntMaze_UMaze-v5", episodes=1, max_episode_steps=5)
    assert load_demonstrations(collect(ant, tmp_path / "d4rl").path).obs_dim == 31
    with_forces = CollectConfig(**{**vars(ant), "contact_forces": True})
    assert load_demonstrations(collect(with_forces, tmp_path / "cfrc").path).obs_dim == 109


def test_make_demos_transitions_cli(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], reference: tuple[Path, DatasetSummary],
) -> None:
    out = tmp_path / "cli"
    args = ["--env", "PointMaze_UMaze-v3", "--transitions", "600", "--shard-size", "150", "--noise", "0.1",
            "--seed", "4", "--workers", "1", "--out", str(out)]
    assert make_demos.main(args) == 0
    captured = capsys.readouterr()
    assert f"transitions {reference[1].transitions}," in captured.out
    assert "4 shards, 4 this run" in captured.out
    assert "/600 [" in captured.err  # the bar counts transitions
    assert f"{reference[1].transitions}/{reference[1].transitions} [" in captured.err
    assert "shards=4/4" in captured.err
    assert content(out) == content(reference[0])
    assert make_demos.main(args) == 0
    assert "4 shards, 0 this run" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        make_demos.build_parser().parse_args(["--episodes", "2", "--transitions", "5"])

"""The learner's thread count follows the update times it measures (ThreadTuner), and never changes a run."""

from __future__ import annotations

import pytest

from sas_ros.errors import ConfigError
from sas_ros.rl import SacConfig, SacDiscrete
from sas_ros.rl.pipeline import learner_thread_choices
from sas_ros.rl.threads import ThreadTuner

FAST, SLOW = 0.010, 0.040


def feed(tuner: ThreadTuner, seconds: dict[int, float], n: int) -> list[int]:
    """``n`` updates, each taking ``seconds[threads]``; the thread count of each."""
    counts = []
    for _ in range(n):
        counts.append(tuner.threads)
        tuner.record(seconds[tuner.threads])
    return counts


def test_it_keeps_two_threads_on_idle_cores_and_probes_one_now_and_then() -> None:
    tuner = ThreadTuner((2, 1), probe_updates=8, period_updates=100)
    counts = feed(tuner, {2: FAST, 1: 1.6 * FAST}, 400)
    assert counts[:8] == [2] * 8 and counts[8:16] == [1] * 8  # the first probe once a window is timed
    assert tuner.current == 2 and tuner.switches == 0
    assert counts.count(1) == 8 * 4  # one probe per period: what two threads' speed costs on idle cores


def test_it_drops_to_one_thread_while_another_process_keeps_a_core_busy_and_comes_back_after() -> None:
    tuner = ThreadTuner((2, 1), probe_updates=8, period_updates=100)
    feed(tuner, {2: FAST, 1: 1.6 * FAST}, 50)
    busy = {2: 4 * FAST, 1: 2 * FAST}  # two threads waiting on each other beside a busy core
    counts = feed(tuner, busy, 300)
    assert tuner.current == 1 and tuner.switches == 1
    assert counts[-100:].count(2) <= 8  # after the switch, only probes run at two
    feed(tuner, {2: FAST, 1: 1.6 * FAST}, 120)  # the other process is gone
    assert tuner.current == 2 and tuner.switches == 2


def test_a_probe_must_be_clearly_faster_to_switch() -> None:
    tuner = ThreadTuner((2, 1), probe_updates=8, period_updates=50, margin=0.05)
    feed(tuner, {2: FAST, 1: 0.98 * FAST}, 500)
    assert tuner.current == 2 and tuner.switches == 0


def test_one_choice_never_probes() -> None:
    tuner = ThreadTuner((1,), probe_updates=4, period_updates=4)
    assert set(feed(tuner, {1: FAST}, 100)) == {1}


@pytest.mark.parametrize(("choices", "probe", "period"), [((), 8, 100), ((2, 2), 8, 100), ((0, 1), 8, 100),
                                                          ((2, 1), 0, 100), ((2, 1), 200, 100)])
def test_bad_settings_are_one_config_error(choices: tuple[int, ...], probe: int, period: int) -> None:
    with pytest.raises(ConfigError):
        ThreadTuner(choices, probe_updates=probe, period_updates=period)


def test_only_the_authors_agent_gets_a_second_thread_and_only_where_it_leaves_updates_unchanged() -> None:
    big = SacDiscrete(31, 64, SacConfig(hidden=(256, 256, 256, 256), batch_size=256))
    choices = learner_thread_choices(big)
    assert choices in {(2, 1), (2,)}  # (2,) where a thread count would change an update's bits
    assert learner_thread_choices(SacDiscrete(31, 64, SacConfig(hidden=(256, 256)))) == (1,)

"""skills/streamer: the skill executor's state machine in process, every case its DDS tests check and more."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from sas_ros.interfaces import TaskState
from sas_ros.nodes.params import SkillExecutorParams
from sas_ros.skills import Skill, VocabConfig, Vocabulary
from sas_ros.skills.streamer import Batch, Command, SkillStreamer, Status

LENGTHS = (3, 1, 2, 4)
"""The test vocabulary's skills: skill k's action i is (k + 1) / 10 + i / 100 (1-dimensional)."""


def params(**changes: object) -> SkillExecutorParams:
    """The executor's own parameters at their defaults, but a command per step unless ``lockstep_batch`` says."""
    return SkillExecutorParams(**{"lockstep_batch": False, **changes})  # type: ignore[arg-type]


def actions_of(skill: int, scale: float = 1.0) -> np.ndarray:
    return scale * ((skill + 1) / 10 + np.arange(LENGTHS[skill])[:, None] / 100)


def vocabulary(scale: float = 1.0) -> Vocabulary:
    skills = tuple(Skill(actions=actions_of(k, scale), primitive_ids=(0,) * n, count=1, q=np.zeros(1), score=None,
                         token_id=k) for k, n in enumerate(LENGTHS))
    return Vocabulary(skills=skills, config=VocabConfig(method="freq", n_max=4, n_min=2), centroids=np.zeros((1, 1)),
                      obs_dims=(0,), merges=())


def state(step: int, episode: int = 0, *, terminated: bool = False, truncated: bool = False) -> TaskState:
    return TaskState(episode, step, 0.0, terminated, truncated, False, np.full(1, float(step)))


class Recorder:
    """The streamer's reject and log, kept."""

    def __init__(self) -> None:
        self.rejected: list[tuple[str, str]] = []
        self.lines: list[str] = []


def streamer(settings: SkillExecutorParams | None = None, vocab: Vocabulary | None = None) -> tuple[SkillStreamer, Recorder]:
    seen = Recorder()
    out = SkillStreamer(settings or params(), reject=lambda topic, why: seen.rejected.append((topic, why)),
                        log=seen.lines.append)
    out.set_vocabulary(vocab or vocabulary())
    return out, seen


def commands(outputs: list) -> list[float]:
    """The values of the Command outputs (1-dimensional actions), for comparison with pytest.approx."""
    return [float(o.values[0]) for o in outputs if isinstance(o, Command)]


def statuses(outputs: list) -> list[Status]:
    return [o for o in outputs if isinstance(o, Status)]


def run_lockstep(s: SkillStreamer, first: list, start: int = 0, episode: int = 0, steps: int = 20) -> list:
    """Answer every command with the next state (a lockstep sim) until the stream goes quiet."""
    outputs, step = list(first), start
    pending = bool(first)
    for _ in range(steps):
        if not pending:
            break
        step += 1
        new = s.on_state(state(step, episode))
        outputs += new
        pending = any(isinstance(o, Command) for o in new)
    return outputs


# --- lockstep, a command per step ---------------------------------------------------------------
def test_every_skill_streams_exactly_its_actions_one_per_state_and_reports_at_the_last_ones_state() -> None:
    s, _ = streamer()
    assert s.on_state(state(0)) == []
    step = 0
    for k, n in enumerate(LENGTHS):
        out = run_lockstep(s, s.on_skill(k), start=step)
        np.testing.assert_array_equal(commands(out), actions_of(k)[:, 0])
        assert statuses(out) == [Status(k, n, n, interrupted=False)]
        assert isinstance(out[-1], Status)  # after the state its last action led to
        step += n
    assert s.skills_executed == len(LENGTHS) and not s.busy


def test_an_id_before_any_state_starts_at_the_first_state() -> None:
    s, _ = streamer()
    assert s.on_skill(0) == []
    assert s.busy
    assert commands(s.on_state(state(0))) == pytest.approx([0.1])


def test_a_new_id_while_a_command_is_out_is_decided_at_the_next_state_and_preempts() -> None:
    s, _ = streamer()
    s.on_state(state(0))
    assert commands(s.on_skill(3)) == pytest.approx([0.4])
    assert s.on_skill(0) == []  # the state the command leads to may end the episode: wait for it
    assert s.deferred == 0
    out = s.on_state(state(1))
    assert out == [Status(3, 1, 4, interrupted=True), Command(np.array([0.1]))]


def test_a_deferred_id_outlives_the_episodes_end_and_starts_at_the_next_episodes_first_state() -> None:
    s, _ = streamer()
    s.on_state(state(0))
    s.on_skill(3)
    s.on_skill(0)
    assert s.on_state(state(1, truncated=True)) == [Status(3, 1, 4, interrupted=True)]
    assert s.deferred == 0  # kept: it starts at the next episode's first state
    assert commands(s.on_state(state(0, episode=1))) == pytest.approx([0.1])


def test_queue_mode_runs_the_new_id_after_the_running_skill() -> None:
    s, _ = streamer(params(on_new_skill="queue"))
    s.on_state(state(0))
    first = s.on_skill(3)
    assert s.on_skill(2) == [] and list(s.queue) == [2]
    out = run_lockstep(s, first)
    assert statuses(out) == [Status(3, 4, 4, interrupted=False), Status(2, 2, 2, interrupted=False)]
    np.testing.assert_array_equal(commands(out), np.concatenate([actions_of(3), actions_of(2)])[:, 0])


def test_a_skill_whose_last_action_is_out_is_never_cut() -> None:
    s, _ = streamer()
    s.on_state(state(0))
    s.on_skill(1)  # one step: all of it is out
    s.on_skill(2)  # deferred to the next state
    assert s.on_state(state(1)) == [Status(1, 1, 1, interrupted=False), Command(np.array([0.3]))]
    t, _ = streamer()
    t.on_state(state(0))
    t.on_skill(1)
    t.on_skill(2)
    assert t.on_state(state(0)) == [] and list(t.queue) == [2]  # a repeated state: queued behind it, not cut
    assert commands(t.on_state(state(0))) == [0.2]  # repeated again: its lost command goes out again
    assert t.on_state(state(1)) == [Status(1, 1, 1, interrupted=False), Command(np.array([0.3]))]


@pytest.mark.parametrize("end", ["terminated", "truncated"])
def test_the_episodes_end_cuts_the_skill_and_the_queue_and_the_next_episode_starts_clean(end: str) -> None:
    s, _ = streamer(params(on_new_skill="queue"))
    s.on_state(state(0))
    s.on_skill(3)
    s.on_skill(2)
    s.on_state(state(1))
    assert s.on_state(state(2, **{end: True})) == [Status(3, 2, 4, interrupted=True)]
    assert not s.busy
    assert s.on_state(state(0, episode=1)) == []  # nothing of the old episode leaks into the new one
    assert commands(run_lockstep(s, s.on_skill(2), episode=1)) == pytest.approx([0.3, 0.31])


def test_a_reset_without_an_end_cuts_the_skill_too() -> None:
    s, _ = streamer()
    s.on_state(state(0))
    s.on_skill(3)
    s.on_state(state(1))
    out = s.on_state(state(0, episode=1))
    assert out == [Status(3, 2, 4, interrupted=True)]


def test_a_skill_chosen_at_a_done_state_waits_for_the_next_episode() -> None:
    s, _ = streamer()
    s.on_state(state(5, terminated=True))
    assert s.on_skill(0) == []
    assert commands(s.on_state(state(0, episode=1))) == pytest.approx([0.1])


def test_a_repeated_state_sends_the_lost_command_again() -> None:
    s, _ = streamer()
    s.on_state(state(0))
    s.on_skill(0)
    assert commands(s.on_state(state(1))) == pytest.approx([0.11])
    assert commands(s.on_state(state(1))) == pytest.approx([0.11])  # the bridge repeated it: our command was lost
    assert commands(s.on_state(state(2))) == pytest.approx([0.12])


def test_commands_are_clamped_and_unknown_ids_refused() -> None:
    s, seen = streamer(params(command_min=-0.3, command_max=0.25), vocabulary(scale=-10.0))
    s.on_state(state(0))
    for bad in (99, -1, len(LENGTHS)):
        assert s.on_skill(bad) == []
    assert s.unknown_ids == 3
    assert seen.rejected[0] == ("skill_id", f"unknown skill id 99 (vocabulary has {len(LENGTHS)} skills)")
    assert commands(run_lockstep(s, s.on_skill(0))) == [-0.3, -0.3, -0.3]
    s.settings = params(command_min=-5.0)
    assert commands(run_lockstep(s, s.on_skill(1), start=3)) == [-2.0]


def test_a_new_vocabulary_drops_the_waiting_ids_and_the_running_skill_keeps_its_actions() -> None:
    s, _ = streamer(params(on_new_skill="queue"))
    s.on_state(state(0))
    first = s.on_skill(3)
    s.on_skill(2)
    assert s.set_vocabulary(vocabulary(scale=2.0)) == 1
    out = run_lockstep(s, first)
    assert commands(out) == pytest.approx([0.4, 0.41, 0.42, 0.43])
    assert statuses(out) == [Status(3, 4, 4, interrupted=False)]
    assert commands(s.on_skill(0)) == pytest.approx([0.2])  # the new vocabulary's
    assert s.set_vocabulary(None) == 0


# --- lockstep batches ---------------------------------------------------------------------------
BATCHES = params(lockstep_batch=True)


def test_a_skill_goes_out_as_one_batch_stamped_with_its_state_and_reports_the_steps_the_sim_took() -> None:
    s, _ = streamer(BATCHES)
    s.on_state(state(4))
    (batch,) = s.on_skill(3)
    assert isinstance(batch, Batch) and (batch.skill, batch.episode, batch.step) == (3, 0, 4)
    np.testing.assert_array_equal(batch.commands, actions_of(3))
    for step in (5, 6, 7):
        assert s.on_state(state(step)) == []
        assert s.running is not None and s.running.sent == step - 4
    assert s.on_state(state(8)) == [Status(3, 4, 4, interrupted=False)]


@pytest.mark.parametrize("cut", [1, 2])
def test_a_batch_cut_by_the_episodes_end_reports_its_real_steps(cut: int) -> None:
    s, _ = streamer(BATCHES)
    s.on_state(state(0))
    s.on_skill(3)
    for step in range(1, cut):
        s.on_state(state(step))
    assert s.on_state(state(cut, terminated=True)) == [Status(3, cut, 4, interrupted=True)]
    (batch,) = s.on_state(state(0, episode=1)) + s.on_skill(2)
    assert (batch.episode, batch.step) == (1, 0)


def test_a_reset_while_a_batch_is_out_ends_it() -> None:
    s, _ = streamer(BATCHES)
    s.on_state(state(0))
    s.on_skill(3)
    s.on_state(state(1))
    assert s.on_state(state(0, episode=1)) == [Status(3, 1, 4, interrupted=True)]


@pytest.mark.parametrize("on_new_skill", ["preempt", "queue"])
def test_an_id_arriving_during_a_batch_waits_for_the_state_that_completes_it(on_new_skill: str) -> None:
    s, _ = streamer(replace(BATCHES, on_new_skill=on_new_skill))
    s.on_state(state(0))
    s.on_skill(2)
    assert s.on_skill(0) == []
    assert s.on_state(state(1)) == []
    status, batch = s.on_state(state(2))
    assert status == Status(2, 2, 2, interrupted=False)
    assert isinstance(batch, Batch) and (batch.skill, batch.step) == (0, 2)


@pytest.mark.parametrize("order", ["state_first", "id_first"])
def test_a_lost_batch_is_sent_again_and_the_repeated_choice_not_run_twice(order: str) -> None:
    s, seen = streamer(BATCHES)
    s.on_state(state(0))
    (first,) = s.on_skill(3)
    if order == "state_first":
        (again,) = s.on_state(state(0))  # no step came: the bridge repeats the state
        assert s.on_skill(3) == []  # the policy's repeat of its choice on that state
    else:
        assert s.on_skill(3) == []  # deferred: a batch is out
        (again,) = s.on_state(state(0))
    assert again[:3] == first[:3] == (3, 0, 0) and again.commands is first.commands
    assert seen.lines == ["skill 3 repeated with its start state: not started twice"]
    for step in (1, 2, 3):
        assert s.on_state(state(step)) == []
    assert s.on_state(state(4)) == [Status(3, 4, 4, interrupted=False)]
    (new,) = s.on_skill(3)  # a real new choice of the same skill
    assert isinstance(new, Batch) and new.step == 4


def test_a_repeated_state_with_another_id_queued_keeps_that_id() -> None:
    s, _ = streamer(replace(BATCHES, on_new_skill="queue"))
    s.on_state(state(0))
    s.on_skill(3)
    s.on_skill(1)
    s.on_state(state(0))
    assert list(s.queue) == [1]


def test_each_skills_batch_is_built_once_and_again_after_the_clamps_or_the_vocabulary_change() -> None:
    s, _ = streamer(BATCHES)
    s.on_state(state(0))
    (one,) = s.on_skill(1)
    assert s.on_state(state(1)) == [Status(1, 1, 1, interrupted=False)]
    (two,) = s.on_skill(1)
    assert two.commands is one.commands and (two.episode, two.step) == (0, 1)
    s.settings = replace(BATCHES, command_max=0.15)
    s.on_state(state(2))
    (three,) = s.on_skill(1)
    assert three.commands is not one.commands
    np.testing.assert_array_equal(three.commands, [[0.15]])
    s.on_state(state(3))
    s.set_vocabulary(vocabulary(scale=0.5))
    (four,) = s.on_skill(1)
    np.testing.assert_array_equal(four.commands, [[0.1]])


def test_a_batch_of_a_replaced_vocabulary_sent_again_keeps_its_own_actions() -> None:
    s, _ = streamer(BATCHES)
    s.on_state(state(0))
    s.on_skill(2)
    s.set_vocabulary(vocabulary(scale=3.0))
    (again,) = s.on_state(state(0))
    np.testing.assert_array_equal(again.commands, actions_of(2))


# --- timer mode ---------------------------------------------------------------------------------
TIMER = params(mode="timer")
MS = 1_000_000


def test_timer_mode_sends_one_action_per_tick_and_reports_with_the_last() -> None:
    s, _ = streamer(TIMER)
    s.on_state(state(0))
    assert s.on_skill(0) == []  # the next tick sends
    outs = [s.on_tick(k * 10 * MS) for k in range(1, 4)]
    assert sum((commands(o) for o in outs), []) == pytest.approx([0.1, 0.11, 0.12])
    assert outs[-1][-1] == Status(0, 3, 3, interrupted=False)
    assert s.on_state(state(1)) == []  # states drive nothing in timer mode


def test_timer_mode_queues_and_preempts_at_once() -> None:
    s, _ = streamer(replace(TIMER, on_new_skill="queue"))
    s.on_skill(1)
    s.on_skill(2)
    assert s.on_tick(MS) == [Command(np.array([0.2])), Status(1, 1, 1, interrupted=False)]
    assert commands(s.on_tick(2 * MS)) == [0.3]
    p, _ = streamer(TIMER)
    p.on_skill(3)
    p.on_tick(MS)
    assert p.on_skill(0) == [Status(3, 1, 4, interrupted=True)]  # no command out to wait for in timer mode
    assert commands(p.on_tick(2 * MS)) == [0.1]


def test_timer_mode_stops_at_the_episodes_end() -> None:
    s, _ = streamer(TIMER)
    s.on_state(state(0))
    s.on_skill(3)
    s.on_tick(MS)
    s.on_tick(2 * MS)
    assert s.on_state(state(2, truncated=True)) == [Status(3, 2, 4, interrupted=True)]
    assert commands(s.on_tick(3 * MS)) == []


@pytest.mark.parametrize(("action", "expected"), [("zero", 0.0), ("hold", 0.12)])
def test_the_watchdog_sends_its_command_when_idle_for_its_timeout(action: str, expected: float) -> None:
    s, _ = streamer(replace(TIMER, watchdog_timeout_s=0.3, watchdog_action=action))
    assert s.on_tick(299 * MS) == []
    assert commands(s.on_tick(300 * MS)) == [0.0]  # before any skill: zeros either way
    s.on_skill(0)
    for k, tick in enumerate((310, 320, 330)):
        assert commands(s.on_tick(tick * MS)) == pytest.approx([actions_of(0)[k, 0]])
    assert s.on_tick(629 * MS) == []  # idle, but not for 0.3 s yet
    assert commands(s.on_tick(630 * MS)) == pytest.approx([expected])
    assert s.on_tick(640 * MS) == []  # the watchdog's command counts as a command


def test_no_watchdog_when_off_or_without_a_vocabulary() -> None:
    s, _ = streamer(replace(TIMER, watchdog_timeout_s=0.0))
    assert s.on_tick(10**12) == []
    t, _ = streamer(TIMER)
    t.set_vocabulary(None)
    assert t.on_tick(10**12) == []

"""sim/driver: sim_bridge's stepping, episodes and batches in process, on a real MuJoCo maze."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from sas_ros.interfaces import CommandBatch, TaskState
from sas_ros.nodes.params import SimBridgeParams
from sas_ros.sim.driver import SimDriver
from sas_ros.sim.mazes import MazeSim, MazeTask


class Events:
    """The driver's listener: what it was told, in order ("reset", (episode, step) or ("end", episode, step))."""

    def __init__(self) -> None:
        self.log: list[object] = []
        self.states: list[TaskState] = []

    def on_reset(self) -> None:
        self.log.append("reset")

    def on_state(self, state: TaskState) -> None:
        self.log.append((state.episode, state.step))
        self.states.append(state)

    def on_episode(self, state: TaskState) -> None:
        self.log.append(("end", state.episode, state.step))


@pytest.fixture
def make() -> Iterator:
    drivers: list[SimDriver] = []

    def build(settings: SimBridgeParams | None = None, task: MazeTask | None = None,
              seed: int = 0) -> tuple[SimDriver, Events]:
        events = Events()
        driver = SimDriver(MazeSim(task or MazeTask(), seed=seed), settings or SimBridgeParams(), events)
        drivers.append(driver)
        return driver, events

    yield build
    for driver in drivers:
        driver.close()


def test_nothing_steps_before_the_start_and_the_start_is_a_reset_and_its_state(make) -> None:  # noqa: ANN001
    driver, events = make()
    driver.on_command(np.zeros(2))
    driver.on_tick()
    assert driver.step(np.zeros(2)) is None and events.log == []
    assert driver.stale(CommandBatch(0, 0, np.zeros((1, 2)))) == "not started"
    driver.start()
    assert events.log == ["reset", (0, 0)]
    assert driver.summary() is None  # no step yet


def test_lockstep_steps_once_per_command_and_its_states_are_the_sims_own(make) -> None:  # noqa: ANN001
    actions = np.random.default_rng(3).uniform(-1, 1, (20, 2))
    plain = MazeSim(MazeTask(), seed=7)
    expected = [plain.reset(), *(plain.step(a) for a in actions)]
    plain.close()
    driver, events = make(seed=7)
    driver.start()
    for a in actions:
        driver.on_command(a)
    assert events.log[1:] == [(0, i) for i in range(21)]
    assert all(a.step == b.step and a.reward == b.reward and a.done == b.done for a, b in zip(events.states, expected, strict=True))
    np.testing.assert_array_equal(np.asarray([s.observation for s in events.states]),
                                  np.asarray([s.observation for s in expected]))
    assert driver.steps_done == 20
    summary = driver.summary()
    assert summary is not None and summary.startswith("20 steps in ") and summary.endswith(", 0 episodes")


def test_realtime_holds_the_last_command_for_each_tick_and_a_reset_zeroes_it(make) -> None:  # noqa: ANN001
    driver, events = make(SimBridgeParams(mode="realtime"))
    driver.start()
    driver.on_command(np.array([0.5, -0.5]))
    assert events.log == ["reset", (0, 0)]  # a command alone steps nothing
    driver.on_tick()
    driver.on_tick()
    assert events.log[2:] == [(0, 1), (0, 2)]
    np.testing.assert_array_equal(driver.sim.last_action, [0.5, -0.5])
    driver.start()
    np.testing.assert_array_equal(driver.held_action, [0.0, 0.0])


def test_truncation_ends_the_episode_and_auto_reset_starts_the_next(make) -> None:  # noqa: ANN001
    driver, events = make(task=MazeTask(max_episode_steps=3))
    driver.start()
    for _ in range(3):
        driver.on_command(np.zeros(2))
    assert events.log == ["reset", (0, 0), (0, 1), (0, 2), (0, 3), ("end", 0, 3), "reset", (1, 0)]
    assert events.states[3].truncated and not events.states[3].terminated
    assert driver.episodes_done == 1


def test_without_auto_reset_the_episode_stays_over_until_a_start(make) -> None:  # noqa: ANN001
    driver, events = make(SimBridgeParams(auto_reset=False), task=MazeTask(max_episode_steps=2))
    driver.start()
    driver.on_command(np.zeros(2))
    driver.on_command(np.zeros(2))
    assert driver.step(np.zeros(2)) is None
    assert events.log[-1] == ("end", 0, 2)
    driver.settings = SimBridgeParams()  # auto_reset on at run time: the next end resets
    driver.start()
    driver.on_command(np.zeros(2))
    driver.on_command(np.zeros(2))
    assert events.log[-3:] == [("end", 1, 2), "reset", (2, 0)]


def test_the_success_radius_judges_reward_and_termination(make) -> None:  # noqa: ANN001
    driver, events = make(SimBridgeParams(success_radius=50.0, auto_reset=False))
    driver.start()
    state = driver.step(np.zeros(2))
    assert state is not None and (state.reward, state.terminated, state.success) == (1.0, True, True)
    assert driver.sim.state is state  # the sim refuses to step on from it
    assert driver.step(np.zeros(2)) is None
    near, _ = make(SimBridgeParams(success_radius=1e-6))
    near.start()
    assert near.step(np.zeros(2)).reward == 0.0  # type: ignore[union-attr]


def test_max_episodes_stops_stepping_and_resetting(make) -> None:  # noqa: ANN001
    driver, events = make(SimBridgeParams(max_episodes=2), task=MazeTask(max_episode_steps=1))
    driver.start()
    for _ in range(4):
        driver.on_command(np.zeros(2))
    assert events.log == ["reset", (0, 0), (0, 1), ("end", 0, 1), "reset", (1, 0), (1, 1), ("end", 1, 1)]
    assert not driver.running and driver.episodes_done == 2


def test_a_batch_applies_only_to_its_state_and_stops_at_the_episodes_end(make) -> None:  # noqa: ANN001
    driver, events = make(task=MazeTask(max_episode_steps=5))
    driver.start()
    assert driver.stale(CommandBatch(0, 3, np.zeros((4, 2)))) == "now episode 0 step 0"
    assert driver.stale(CommandBatch(1, 0, np.zeros((4, 2)))) == "now episode 0 step 0"
    assert driver.stale_batches == 2
    batch = CommandBatch(0, 0, np.full((3, 2), 0.5))
    assert driver.stale(batch) is None
    driver.run_batch(batch.actions)
    assert events.log[2:] == [(0, 1), (0, 2), (0, 3)]
    assert driver.stale(batch) == "now episode 0 step 3"  # sent again for a state it already ran from
    driver.run_batch(np.zeros((6, 2)))  # two steps to the truncation: the rest dropped
    assert events.log[5:] == [(0, 4), (0, 5), ("end", 0, 5), "reset", (1, 0)]
    assert driver.stale_batches == 3


def test_free_cells_are_in_the_maze_and_no_wall(make) -> None:  # noqa: ANN001
    driver, _ = make()
    assert driver.is_free((1, 1)) and driver.is_free((6, 1))
    assert not driver.is_free((0, 0))  # the border wall
    assert not driver.is_free((99, 1)) and not driver.is_free((1, 99)) and not driver.is_free((-1, 1))  # outside


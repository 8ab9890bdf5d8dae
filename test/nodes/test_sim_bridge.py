"""sim_bridge over real DDS: the node in its own process, this test as its controller."""

from __future__ import annotations

import time

import numpy as np
import pytest

from ros_harness import NodeProcess, node_processes, spin_for, spin_until, test_node
from sas_ros.sim.mazes import MazeTask, flatten_observation, make_env, reset_options

pytestmark = pytest.mark.ros


class Controller:
    """The test's side of the bridge: commands out, states (as TaskState) in, from task/state or
    task/state_batch as the nodes take them (``topics``: which of the two delivered)."""

    def __init__(self, node) -> None:  # noqa: ANN001
        from std_msgs.msg import Float64MultiArray

        from sas_ros.nodes.common import STREAM_QOS
        from sas_ros.nodes.convert import task_state_from, task_states_from

        self.node = node
        self.states: list = []
        self.topics: set[str] = set()
        self.pub = node.create_publisher(Float64MultiArray, "command", STREAM_QOS)

        def on_state(topic: str, states: list) -> None:
            self.topics.add(topic)
            self.states.extend(states)

        node.create_subscription(Float64MultiArray, "task/state", lambda m: on_state("task/state", [task_state_from(m)]),
                                 STREAM_QOS)
        node.create_subscription(Float64MultiArray, "task/state_batch",
                                 lambda m: on_state("task/state_batch", task_states_from(m)), STREAM_QOS)

    def wait_first(self) -> None:
        spin_until(self.node, lambda: self.states and self.pub.get_subscription_count() > 0, 30.0, "the first state")

    def step(self, action, expect_state: bool = True) -> object:  # noqa: ANN001
        from std_msgs.msg import Float64MultiArray

        before = len(self.states)
        self.pub.publish(Float64MultiArray(data=[float(a) for a in action]))
        if expect_state:
            spin_until(self.node, lambda: len(self.states) > before, 10.0, "the state after a command")
            return self.states[-1]
        spin_for(self.node, 0.3)
        return None


def test_observations_equal_the_plain_env_and_bad_commands_are_ignored(log_dir) -> None:  # noqa: ANN001
    """Same seed, same actions: the bridge's observations are bit-identical to gymnasium's."""
    actions = np.random.default_rng(3).uniform(-1, 1, (60, 2))
    task = MazeTask()
    env = make_env(task)
    obs, _ = env.reset(seed=7, options=reset_options(task))
    expected = [flatten_observation(obs)]
    for a in actions:
        obs, *_ = env.step(a)
        expected.append(flatten_observation(obs))
    env.close()

    # republish_period_s: the idle time around the bad commands must not bring a repeated state.
    bridge = NodeProcess("sim_bridge", log_dir, params={"seed": 7, "wait_for_subscribers": 1, "republish_period_s": 10.0})
    with test_node() as node, node_processes(bridge):
        ctl = Controller(node)
        ctl.wait_first()
        for i, a in enumerate(actions):
            if i == 10:  # wrong shape, NaN, empty: logged and ignored, no step, no crash
                for bad in ([0.1, 0.2, 0.3], [float("nan"), 0.0], []):
                    assert ctl.step(bad, expect_state=False) is None
                    assert len(ctl.states) == 11
            ctl.step(a)
        assert bridge.alive()
    got = [s.observation for s in ctl.states]
    assert [s.step for s in ctl.states] == list(range(61))
    assert ctl.topics == {"task/state_batch"}  # the default state_batch: each state a record of one
    np.testing.assert_array_equal(np.asarray(got), np.asarray(expected))
    log = bridge.log()
    assert "ignored command: expected 2 finite values, got [0.1, 0.2, 0.3]" in log
    assert "3 commands ignored" in log  # the close() summary counts the NaN and the empty one too


def test_truncation_then_auto_reset(log_dir) -> None:  # noqa: ANN001
    params = {"max_episode_steps": 5, "wait_for_subscribers": 1}
    bridge = NodeProcess("sim_bridge", log_dir, params=params)
    with test_node() as node, node_processes(bridge):
        ctl = Controller(node)
        ctl.wait_first()
        for _ in range(5):
            ctl.step([0.0, 0.0])
        spin_until(node, lambda: len(ctl.states) >= 7, 10.0, "the reset after truncation")
    last, reset = ctl.states[5], ctl.states[6]
    assert (last.episode, last.step, last.truncated, last.terminated, last.success) == (0, 5, True, False, False)
    assert (reset.episode, reset.step, reset.reward, reset.done) == (1, 0, 0.0, False)


def test_success_radius_judges_reward_and_termination(log_dir) -> None:  # noqa: ANN001
    """A radius larger than the maze: the first step reaches the goal (reward 1, terminated, success)."""
    bridge = NodeProcess("sim_bridge", log_dir, params={"success_radius": 50.0, "wait_for_subscribers": 1,
                                                         "auto_reset": False}, name="wide_goal")
    with test_node() as node, node_processes(bridge):
        ctl = Controller(node)
        ctl.wait_first()
        state = ctl.step([0.0, 0.0])
        assert (state.reward, state.terminated, state.success) == (1.0, True, True)
        assert ctl.step([0.0, 0.0], expect_state=False) is None  # no auto_reset: the episode stays over


def test_reset_service_with_cells_from_parameters(log_dir) -> None:  # noqa: ANN001
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger

    bridge = NodeProcess("sim_bridge", log_dir, params={"wait_for_subscribers": 1})
    with test_node() as node, node_processes(bridge):
        ctl = Controller(node)
        ctl.wait_first()
        for _ in range(3):
            ctl.step([1.0, 0.0])
        reset = node.create_client(Trigger, "task/reset")
        set_params = node.create_client(SetParameters, "sim_bridge/set_parameters")
        spin_until(node, lambda: reset.service_is_ready() and set_params.service_is_ready(), 10.0, "the services")

        def call(client, request):  # noqa: ANN001, ANN202
            future = client.call_async(request)
            spin_until(node, future.done, 10.0, "a service reply")
            return future.result()

        def set_cell(name: str, cell: list[int]):  # noqa: ANN202
            value = ParameterValue(type=ParameterType.PARAMETER_INTEGER_ARRAY, integer_array_value=cell)
            return call(set_params, SetParameters.Request(parameters=[Parameter(name=name, value=value)])).results[0]

        assert not set_cell("goal_cell", [0, 0]).successful  # a wall
        assert set_cell("goal_cell", [3, 4]).successful
        assert set_cell("start_cell", [5, 4]).successful
        reply = call(reset, Trigger.Request())
        assert reply.success
        spin_until(node, lambda: ctl.states[-1].episode == 1, 10.0, "the state after the reset")
        state = ctl.states[-1]
        assert (state.step, state.done) == (0, False)
        # Maze cells are 1 m with ±0.25 m noise (the env's own); Medium's (3, 4) is at (0.5, 0.5).
        np.testing.assert_allclose(state.observation[-2:], [0.5, 0.5], atol=0.26)
        np.testing.assert_allclose(state.observation[:2], [0.5, -1.5], atol=0.26)
        assert ctl.step([0.0, 0.0]).step == 1  # the new episode steps on
        # [-1, -1]: back to the maze's goal (Medium's (1, 6) at (2.5, 2.5)); []: the env draws the start,
        # where it used to fall back to the start-up cell ((6, 1) at (-2.5, -2.5))
        assert set_cell("goal_cell", [-1, -1]).successful
        assert set_cell("start_cell", []).successful
        starts = []
        for episode in (2, 3, 4):
            assert call(reset, Trigger.Request()).success
            spin_until(node, lambda e=episode: ctl.states[-1].episode == e, 10.0, "the state after the reset")
            np.testing.assert_allclose(ctl.states[-1].observation[-2:], [2.5, 2.5], atol=0.26)
            starts.append(ctl.states[-1].observation[:2])
        assert any(np.abs(xy - [-2.5, -2.5]).max() > 0.26 for xy in starts), starts  # not all at (6, 1)


def test_realtime_mode_holds_the_command_and_publishes_sim_time(log_dir) -> None:  # noqa: ANN001
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from sas_ros.nodes.common import STREAM_QOS

    bridge = NodeProcess("sim_bridge", log_dir, params={"mode": "realtime", "wait_for_subscribers": 1})
    with test_node() as node, node_processes(bridge):
        clocks: list[int] = []
        joints: list = []
        node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec * 10**9 + m.clock.nanosec),
                                 STREAM_QOS)
        node.create_subscription(JointState, "joint_states", joints.append, STREAM_QOS)
        ctl = Controller(node)
        ctl.wait_first()
        spin_until(node, lambda: len(clocks) > 10 and len(joints) > 10, 10.0, "clock and joint states")
        ctl.pub.publish(Float64MultiArray(data=[1.0, 0.0]))
        wall0, sim0, before = time.monotonic(), clocks[-1], len(joints)
        spin_for(node, 1.0)
        wall, sim = time.monotonic() - wall0, (clocks[-1] - sim0) / 1e9
    assert ctl.topics == {"task/state"}  # state_batch (the default) is for lockstep only
    assert "states on task/state\n" in bridge.log()
    # Sim time follows wall time at the physics rate (100 Hz, dt 0.01 s), within scheduling slack.
    assert 0.6 * wall < sim <= 1.05 * wall + 0.02
    assert np.all(np.diff(clocks) == 10_000_000)  # one 10 ms step per message, none skipped
    last = joints[-1]
    assert last.name == ["ball_x", "ball_y"]
    assert last.header.stamp.sec * 10**9 + last.header.stamp.nanosec in clocks  # stamped with sim time
    assert list(last.effort) == [1.0, 0.0]
    # The held command drives the ball right until it meets the wall two cells on.
    assert max(j.velocity[0] for j in joints[before:]) > 0.5
    assert last.position[0] > joints[before].position[0] + 0.5
    states = ctl.states
    assert all(b.step == a.step + 1 for a, b in zip(states[1:], states[2:]) if b.episode == a.episode)


def test_an_antmaze_bridge_takes_the_mazes_cells_and_d4rls_observation(log_dir) -> None:  # noqa: ANN001
    task = MazeTask(env_id="AntMaze_UMaze-v5")
    env = make_env(task)
    maze = env.unwrapped.maze
    start, goal = (maze.cell_rowcol_to_xy(np.asarray(cell)) for cell in (task.start_cell, task.goal_cell))
    env.close()
    bridge = NodeProcess("sim_bridge", log_dir, params={"env_id": "AntMaze_UMaze-v5", "wait_for_subscribers": 1})
    with test_node() as node, node_processes(bridge):
        ctl = Controller(node)
        ctl.wait_first()
        first = ctl.states[0]
    assert first.observation.shape == (31,)  # D4RL's 29 (qpos, qvel) and the goal
    noise = 0.25 * maze.maze_size_scaling + 0.01
    np.testing.assert_allclose(first.observation[-4:-2], start, atol=noise)
    np.testing.assert_allclose(first.observation[-2:], goal, atol=noise)
    assert "cells [3, 1] -> [1, 1], 700 steps per episode, obs dim 31," in bridge.log()


def test_viewer_topics_come_at_their_rates_and_the_maze_is_latched(log_dir) -> None:  # noqa: ANN001
    """odom and path at most at their rates whatever the step rate, task/episode once per episode,
    and maze/markers (the maze map's walls) for a subscriber that joins late."""
    from nav_msgs.msg import Odometry, Path
    from std_msgs.msg import Int32MultiArray
    from visualization_msgs.msg import MarkerArray

    from sas_ros.nodes.common import LATCHED_QOS, STREAM_QOS

    params = {"max_episode_steps": 20, "wait_for_subscribers": 1, "state_batch": False, "odom_rate_hz": 20.0,
              "path_rate_hz": 5.0}
    bridge = NodeProcess("sim_bridge", log_dir, params=params)
    got: dict[str, list] = {"odom": [], "path": [], "episode": [], "maze": []}
    with test_node() as node, node_processes(bridge):
        for topic, kind, key in (("odom", Odometry, "odom"), ("path", Path, "path"),
                                 ("task/episode", Int32MultiArray, "episode")):
            node.create_subscription(kind, topic, lambda m, key=key: got[key].append((time.monotonic(), m)), STREAM_QOS)
        ctl = Controller(node)
        ctl.wait_first()
        started = time.monotonic()
        for _ in range(50):  # 2.5 episodes, as fast as the round trips go
            ctl.step([1.0, 1.0])
        spin_for(node, 0.2)
        seconds = time.monotonic() - started
        node.create_subscription(MarkerArray, "maze/markers", lambda m: got["maze"].append(m), LATCHED_QOS)
        spin_until(node, lambda: got["maze"], 10.0, "the latched maze/markers")
    assert [list(m.data) for _, m in got["episode"]] == [[0, 20, 0, 1], [1, 20, 0, 1]]
    for key, rate in (("odom", 20.0), ("path", 5.0)):
        stamps = [t for t, _ in got[key]]
        assert 1 <= len(stamps) <= seconds * rate + 2, (key, len(stamps), seconds)
        assert all(b - a > 0.5 / rate for a, b in zip(stamps, stamps[1:])), key  # DDS may bunch two a little
    for _, odom in got["odom"]:  # the pose of a state at its sim time (a reset shares its episode end's)
        assert (odom.header.frame_id, odom.child_frame_id) == ("map", "base_link")
        steps = round((odom.header.stamp.sec * 1e9 + odom.header.stamp.nanosec) / 1e7)  # dt 0.01 s
        xy = [odom.pose.pose.position.x, odom.pose.pose.position.y]
        at = [s.observation[-4:-2] for s in ctl.states if 20 * s.episode + s.step == steps]
        assert any(np.allclose(xy, a, atol=1e-12) for a in at), (steps, xy, at)
    assert len(got["path"][-1][1].poses) <= 21
    env = make_env(MazeTask())
    maze = env.unwrapped.maze
    expected = sorted(tuple(maze.cell_rowcol_to_xy(np.array([r, c])).round(6)) for r, row in enumerate(maze.maze_map)
                      for c, wall in enumerate(row) if wall == 1)
    env.close()
    walls = {m.ns: m for m in got["maze"][-1].markers}["walls"]
    assert sorted((round(p.x, 6), round(p.y, 6)) for p in walls.points) == expected


@pytest.mark.parametrize(("params", "message"), [
    ({"start_cell": [0, 0]}, "start_cell [0, 0] is a wall or outside the PointMaze_Medium-v3 maze"),
    ({"mode": "fast"}, "mode must be 'lockstep' or 'realtime', got 'fast'"),
    ({"success_radius": 0.0}, "success_radius must be > 0, got 0.0"),
    ({"env_id": "PointMaze_Huge-v3"}, "env_id 'PointMaze_Huge-v3': Environment `PointMaze_Huge` doesn't exist."),
])
def test_bad_parameters_stop_the_node_with_one_line(log_dir, params, message) -> None:  # noqa: ANN001
    bridge = NodeProcess("sim_bridge", log_dir, params=params)
    assert bridge.wait(timeout=30) == 2
    assert message in bridge.log()
    assert "Traceback" not in bridge.log()

"""Every node's parameters: one frozen dataclass per node, ROS-free, by executable name in :data:`NODE_PARAMS`.

Each field is one ROS parameter (:func:`sas_ros.settings.param`: default, description, read-only, what
"off" means); ``__post_init__`` checks values, so a bad ``-p``, YAML entry or run-time change is refused in
one line. The nodes declare them (``declare_params``); config/, docs/parameters.md and the tests read them
here without starting ROS.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sas_ros.config import SacConfig
from sas_ros.data.reader.mapping import FieldSpec, TopicMapping
from sas_ros.errors import ConfigError
from sas_ros.interfaces import TRANSITION_TOPIC
from sas_ros.runtime.process import TIME_SLICE_US_RANGE
from sas_ros.settings import embed, param
from sas_ros.sim.mazes import MAZE_DEFAULT, MazeTask
from sas_ros.skills import VocabConfig


def vocabulary_file_param() -> Any:  # noqa: ANN401 - a dataclass field
    """The ``vocabulary_file`` parameter of the nodes that use a vocabulary (``VocabularyFeed``)."""
    return param(None, "vocabulary JSON file", off="wait for the latched /skill_vocabulary", read_only=True)


@dataclass(frozen=True)
class VocabBuilderParams:
    bag: list[str] = param([], "demonstration bag(s) (rosbag2 dir, .mcap, Minari dir, .hdf5, .npz)", read_only=True)
    output: str = param("vocabulary.json", "where to write the vocabulary file", read_only=True)
    vocab: VocabConfig = embed(VocabConfig, read_only=True)
    action_field: str | None = param(None, "'/topic[:field]' of the actions", off="the sas_ros bag layout",
                                     read_only=True)
    observation_fields: list[str] = param([], "'/topic[:field]' list concatenated into the observation", read_only=True)
    episode_marker: str | None = param(None, "topic whose every message starts an episode", off="none", read_only=True)
    episode_field: str | None = param(None, "'/topic:field' whose change of value starts an episode", off="none",
                                      read_only=True)
    time_gap_s: float | None = param(None, "start an episode after a gap this long between actions", off="off",
                                     read_only=True)
    reset_jump: float | None = param(None, "start an episode when the observation jumps this far", off="off",
                                     read_only=True)
    drop_invalid: bool = param(False, "drop (and log) invalid episodes instead of failing", read_only=True)
    exit_after_write: bool = param(False, "exit once the file is written instead of serving it", read_only=True)

    def __post_init__(self) -> None:
        if not self.bag:
            msg = "parameter 'bag' is required (-p bag:=path/to/bag, or a list)"
            raise ConfigError(msg)
        # Checked now, not after a bag that may take minutes to load.
        self.mapping()

    def mapping(self) -> TopicMapping | None:
        if self.action_field is None:
            if self.observation_fields:
                msg = "observation_fields needs action_field too (or neither, for the sas_ros layout)"
                raise ConfigError(msg)
            return None
        return TopicMapping(
            action=FieldSpec.parse(self.action_field),
            observations=tuple(FieldSpec.parse(f) for f in self.observation_fields),
            episode_marker=self.episode_marker,
            episode_field=FieldSpec.parse(self.episode_field) if self.episode_field is not None else None,
            time_gap_s=self.time_gap_s,
            reset_jump=self.reset_jump,
        )


@dataclass(frozen=True)
class PolicyParams:
    vocabulary_file: str | None = vocabulary_file_param()
    checkpoint: str | None = param(
        None, "policy weights file: the learner's <checkpoint>.policy.npz, beside its checkpoint",
        off="random until weights arrive",
    )
    deterministic: bool = param(False, "pick the most probable skill instead of sampling")
    seed: int = param(0, "seed of skill sampling", read_only=True)
    publish_transitions: bool = param(True, "publish finished SMDP transitions on transitions")
    progress_period_episodes: int = param(10, "log a progress line every N episodes (0: never)")
    wait_for_subscribers: int = param(1, "choose no skill until skill_id has this many subscribers (executor, recorder)")
    wait_for_transition_subscribers: int = param(
        0, "choose no skill until transitions has this many subscribers (learner, recorder): a learner that "
        "joins late loses none, which pacing would wait for forever",
    )
    updates_per_decision: float = param(
        0.0, "pace rollouts to the learner: after n decisions the next one waits for weights of version "
        "(updates) >= this x (n - max(pace_after_decisions, 1) + 1); 0: never wait (N workers: the learner's "
        "updates_per_transition / N)",
    )
    pace_after_decisions: int = param(0, "decisions made without waiting (the learner's learning_starts)")

    def __post_init__(self) -> None:
        for name in ("progress_period_episodes", "pace_after_decisions", "wait_for_subscribers",
                     "wait_for_transition_subscribers"):
            if getattr(self, name) < 0:
                msg = f"{name} must be >= 0, got {getattr(self, name)}"
                raise ConfigError(msg)
        if self.updates_per_decision < 0:
            msg = f"updates_per_decision must be >= 0, got {self.updates_per_decision}"
            raise ConfigError(msg)


@dataclass(frozen=True)
class SkillExecutorParams:
    vocabulary_file: str | None = vocabulary_file_param()
    mode: str = param(
        "lockstep", "'lockstep' (next skill, or action, when the sim reports the last one's state) or 'timer'", read_only=True,
    )
    control_rate_hz: float = param(
        100.0, "timer mode: command rate (node clock: wall, or sim with use_sim_time)", read_only=True,
    )
    on_new_skill: str = param("preempt", "a new skill id mid-skill: 'preempt' the running one or 'queue' it")
    command_min: float = param(-1.0, "every command value is clamped to [command_min, command_max]")
    command_max: float = param(1.0, "every command value is clamped to [command_min, command_max]")
    watchdog_timeout_s: float = param(0.5, "timer mode: send the watchdog command when idle this long (0: off)")
    thread_priority: int = param(
        0, "timer mode: SCHED_FIFO priority 1-99 of the executor's thread (needs CAP_SYS_NICE; 0: normal)",
        read_only=True,
    )
    thread_slice_us: int = param(
        100, "timer mode, normal scheduling: time slice (us, 100-100000) the executor's threads ask of the kernel "
        "(Linux >= 6.12, no privileges), so that a waking tick preempts a running thread; 0: the kernel's",
        read_only=True,
    )
    sim_time_check_s: float = param(
        2.0, "timer mode on sim time: warn when work waits and sim time stood still this long (0: off)", read_only=True,
    )
    watchdog_action: str = param("zero", "watchdog command: 'zero' or 'hold' (repeat the last command)")
    tick_phase_after_state: float = param(
        0.5, "timer mode on the wall clock: tick this fraction of a period after task/state arrives (a realtime "
        "sim's physics tick), so the two never wake together; < 0: off", read_only=True,
    )
    lockstep_batch: bool = param(
        True, "lockstep: send each skill as one command_batch (sas_ros's sim_bridge; a batch is never preempted); "
        "false: a command per step, for other simulators; timer mode: no effect", read_only=True,
    )
    marker_rate_hz: float = param(
        10.0, "the skill in progress on skill/markers at most this often, as task states arrive; 0: off",
        read_only=True,
    )

    def __post_init__(self) -> None:
        choices = {"mode": ("lockstep", "timer"), "on_new_skill": ("preempt", "queue"), "watchdog_action": ("zero", "hold")}
        for name, allowed in choices.items():
            if getattr(self, name) not in allowed:
                msg = f"{name} must be one of {allowed}, got {getattr(self, name)!r}"
                raise ConfigError(msg)
        if self.control_rate_hz <= 0:
            msg = f"control_rate_hz must be > 0, got {self.control_rate_hz}"
            raise ConfigError(msg)
        if self.watchdog_timeout_s < 0 or self.sim_time_check_s < 0:
            msg = f"watchdog_timeout_s and sim_time_check_s must be >= 0, got {self.watchdog_timeout_s}, {self.sim_time_check_s}"
            raise ConfigError(msg)
        if not 0 <= self.thread_priority <= 99:  # noqa: PLR2004 - the SCHED_FIFO range
            msg = f"thread_priority must be in 0..99, got {self.thread_priority}"
            raise ConfigError(msg)
        low, high = TIME_SLICE_US_RANGE
        if self.thread_slice_us and not low <= self.thread_slice_us <= high:
            msg = f"thread_slice_us must be {low}-{high} (0: the kernel's), got {self.thread_slice_us}"
            raise ConfigError(msg)
        if self.tick_phase_after_state >= 1.0:
            msg = f"tick_phase_after_state must be < 1 period (< 0: off), got {self.tick_phase_after_state}"
            raise ConfigError(msg)
        if self.command_min > self.command_max:
            msg = f"command_min {self.command_min} > command_max {self.command_max}"
            raise ConfigError(msg)
        if self.marker_rate_hz < 0:
            msg = f"marker_rate_hz must be >= 0 (0: off), got {self.marker_rate_hz}"
            raise ConfigError(msg)

    @property
    def sends_batches(self) -> bool:
        """Whether skills go out as command_batch records: lockstep_batch matters in lockstep mode only."""
        return self.lockstep_batch and self.mode == "lockstep"


@dataclass(frozen=True)
class SimBridgeParams:
    env_id: str = param("PointMaze_Medium-v3", "gymnasium-robotics maze id (PointMaze_*-v3, AntMaze_*-v5)", read_only=True)
    start_cell: list[int] = param(
        list(MAZE_DEFAULT), "[row, col] start cell of later resets; [-1, -1]: the maze's (config/maze_tasks.yaml); "
        "[] lets the env draw one",
    )
    goal_cell: list[int] = param(
        list(MAZE_DEFAULT), "[row, col] goal cell of later resets; [-1, -1]: the maze's (config/maze_tasks.yaml); "
        "[] lets the env draw one",
    )
    max_episode_steps: int | None = param(
        None, "primitive steps before truncation", off="the maze's (config/maze_tasks.yaml)", read_only=True,
    )
    success_radius: float = param(0.45, "goal reached (reward 1, terminated) within this distance (env's own: 0.45)")
    include_cfrc_ext_in_observation: bool = param(
        False, "AntMaze: add the 78 contact forces to the observation (109 values; false: D4RL's 29 and the goal, 31)",
        read_only=True,
    )
    seed: int = param(0, "seed of the first reset", read_only=True)
    mode: str = param(
        "lockstep", "'lockstep' (one step per command, or per action of a command_batch) or 'realtime' (physics rate, "
        "hold last command)", read_only=True,
    )
    auto_reset: bool = param(True, "start the next episode as soon as one terminates or truncates")
    max_episodes: int = param(0, "stop stepping after this many episodes (0: no limit)")
    republish_period_s: float = param(
        1.0, "lockstep: republish the last state if no command came for this long", read_only=True,
    )
    publish_clock: bool = param(True, "publish sim time on /clock", read_only=True)
    wait_for_subscribers: int = param(
        0, "hold the first state until task/state (task/state_batch) has this many subscribers", read_only=True,
    )
    state_batch: bool = param(
        True, "lockstep: publish states on task/state_batch, a command_batch's states in one message (false: each "
        "on task/state); realtime mode: no effect", read_only=True,
    )
    wait_timeout_s: float = param(
        30.0, "give up waiting for subscribers after this long and start anyway", read_only=True,
    )
    maze_rate_hz: float = param(
        2.0, "latched maze/markers (walls, start, goal): sent at the first reset, then at most this often when "
        "start or goal moved; 0: off", read_only=True,
    )
    odom_rate_hz: float = param(
        30.0, "the robot's nav_msgs/Odometry on odom at most this often, after a step; 0: off", read_only=True,
    )
    path_rate_hz: float = param(
        0.0, "the episode's nav_msgs/Path on path at most this often (it keeps every step's position); 0: off",
        read_only=True,
    )

    def __post_init__(self) -> None:
        if self.mode not in ("lockstep", "realtime"):
            msg = f"mode must be 'lockstep' or 'realtime', got {self.mode!r}"
            raise ConfigError(msg)
        if self.republish_period_s <= 0:
            msg = f"republish_period_s must be > 0, got {self.republish_period_s}"
            raise ConfigError(msg)
        if self.success_radius <= 0:
            msg = f"success_radius must be > 0, got {self.success_radius}"
            raise ConfigError(msg)
        for name in ("start_cell", "goal_cell"):
            if len(getattr(self, name)) not in (0, 2):
                msg = f"{name} must be [row, col], [-1, -1] or [], got {getattr(self, name)}"
                raise ConfigError(msg)
        if self.max_episode_steps is not None and self.max_episode_steps < 0:
            msg = f"max_episode_steps must be >= 1, or 0 for the maze's, got {self.max_episode_steps}"
            raise ConfigError(msg)
        for name in ("maze_rate_hz", "odom_rate_hz", "path_rate_hz"):
            if getattr(self, name) < 0:
                msg = f"{name} must be >= 0 (0: off), got {getattr(self, name)}"
                raise ConfigError(msg)

    @property
    def batches_states(self) -> bool:
        """Whether states go out on task/state_batch: state_batch matters in lockstep mode only."""
        return self.state_batch and self.mode == "lockstep"

    def task(self) -> MazeTask:
        return MazeTask.from_dict(
            {
                "env_id": self.env_id,
                "start_cell": self.start_cell,
                "goal_cell": self.goal_cell,
                "max_episode_steps": self.max_episode_steps,
                "include_cfrc_ext_in_observation": self.include_cfrc_ext_in_observation,
            },
        )


@dataclass(frozen=True)
class LearnerParams:
    vocabulary_file: str | None = vocabulary_file_param()
    sac: SacConfig = embed(SacConfig, read_only=True)
    torch_threads: int = param(1, "torch intra-op threads (the sim and executor need the other cores)", read_only=True)
    seed: int = param(0, "seed of networks and replay sampling", read_only=True)
    publish_period_s: float = param(2.0, "publish new weights at most this often", read_only=True)
    checkpoint: str | None = param(
        None, "checkpoint file written periodically and at shutdown, the policy's weights beside it "
              "(<checkpoint>.policy.npz, for the policy's checkpoint)", off="none", read_only=True,
    )
    checkpoint_period_s: float = param(60.0, "seconds between checkpoints", read_only=True)
    resume: str | None = param(None, "checkpoint to resume from (agent and replay buffer)", off="start afresh",
                               read_only=True)
    transition_topics: list[str] = param([TRANSITION_TOPIC], "topics of SMDP transitions, one per rollout worker", read_only=True)
    bags: list[str] = param([], "recorded bags whose transition topics fill the replay buffer at start", read_only=True)
    stats_period_s: float | None = param(10.0, "log a progress line this often", off="never", read_only=True)

    def __post_init__(self) -> None:
        for name in ("publish_period_s", "checkpoint_period_s"):
            if getattr(self, name) <= 0:
                msg = f"{name} must be > 0, got {getattr(self, name)}"
                raise ConfigError(msg)
        if not self.transition_topics:
            msg = "transition_topics must name at least one topic"
            raise ConfigError(msg)
        if self.torch_threads < 1:
            msg = f"torch_threads must be >= 1, got {self.torch_threads}"
            raise ConfigError(msg)
        if self.stats_period_s is not None and self.stats_period_s < 0:
            msg = f"stats_period_s must be >= 0 (0: never), got {self.stats_period_s}"
            raise ConfigError(msg)


@dataclass(frozen=True)
class RecorderParams:
    output: str | None = param(None, "bag directory to create", off="runs/<UTC timestamp>/bag", read_only=True)
    topics: list[str] = param([], "topics to record ('/name' or '/name:pkg/msg/Type'); empty: all discovered")
    exclude: list[str] = param([], "topics never recorded", read_only=True)
    storage: str = param("mcap", "'mcap' or 'sqlite3'", read_only=True)
    compression: str | None = param(None, "'zstd': file compression, applied on close", off="none",
                                    choices=("zstd",), read_only=True)
    discovery_period_s: float = param(0.2, "how often to look for new topics")
    split_max_bytes: int | None = param(
        None, "start a new storage file before its message payload exceeds this many bytes", off="one file",
        read_only=True,
    )
    split_max_duration_s: float | None = param(
        None, "start a new storage file once its messages span this many seconds", off="one file", read_only=True,
    )

    def __post_init__(self) -> None:
        if self.discovery_period_s <= 0:
            msg = f"discovery_period_s must be > 0, got {self.discovery_period_s}"
            raise ConfigError(msg)
        if any(limit is not None and limit < 0 for limit in (self.split_max_bytes, self.split_max_duration_s)):
            msg = (
                f"split_max_bytes and split_max_duration_s must be >= 0 (0: no split), "
                f"got {self.split_max_bytes} and {self.split_max_duration_s}"
            )
            raise ConfigError(msg)


@dataclass(frozen=True)
class PlayerParams:
    bag: str = param("", "bag directory (rosbag2) to play", read_only=True)
    rate: float = param(1.0, "playback speed factor (2.0: twice as fast)", read_only=True)
    loop: bool = param(False, "start over at the end", read_only=True)
    start_offset_s: float = param(0.0, "skip this many seconds from the bag's start", read_only=True)
    topics: list[str] = param([], "topics to play; empty: all", read_only=True)
    latched_topics: list[str] = param(
        ["/skill_vocabulary", "/task/goal", "/policy_weights"],
        "topics republished latched (transient local)",
        read_only=True,
    )
    publish_clock: bool = param(False, "publish bag time on /clock", read_only=True)
    wait_for_subscribers_s: float = param(5.0, "before playing, wait up to this long for every topic to have a subscriber", read_only=True)

    def __post_init__(self) -> None:
        if not self.bag:
            msg = "parameter 'bag' is required (-p bag:=path/to/bag)"
            raise ConfigError(msg)
        if self.rate <= 0:
            msg = f"rate must be > 0, got {self.rate}"
            raise ConfigError(msg)


NODE_PARAMS: dict[str, type] = {
    "vocab_builder": VocabBuilderParams,
    "policy": PolicyParams,
    "skill_executor": SkillExecutorParams,
    "sim_bridge": SimBridgeParams,
    "learner": LearnerParams,
    "recorder": RecorderParams,
    "player": PlayerParams,
}

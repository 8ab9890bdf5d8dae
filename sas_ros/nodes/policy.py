"""policy: at each skill boundary maps the observation to a skill id on ``skill_id``.

It follows the task state itself: a skill of length L ends after L steps or at
the episode's end, which is when the next skill is chosen. At every boundary
it publishes the finished SMDP transition (per-step rewards included) on
``transitions`` for the learner. Until weights arrive (``/policy_weights`` or
the ``checkpoint`` parameter) it picks skills uniformly at random.
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray, Int32, UInt8MultiArray

from sas_ros.errors import SasError
from sas_ros.interfaces import TaskState
from sas_ros.nodes.common import (
    LATCHED_QOS,
    STREAM_QOS,
    VocabularyFeed,
    declare_params,
    rejections_of,
    run_node,
    subscribe_task_states,
)
from sas_ros.nodes.convert import transition_msg
from sas_ros.nodes.params import PolicyParams
from sas_ros.rl import SkillPolicy, UpdateSchedule
from sas_ros.rl.smdp import DecisionTracker
from sas_ros.skills import Vocabulary


class Policy(Node):
    def __init__(self) -> None:
        super().__init__("policy")
        self.params = declare_params(self, PolicyParams)
        self.rng = np.random.default_rng(self.params.seed)
        self.tracker = DecisionTracker()
        # the learner's rule, at this worker's share of its updates
        self.pacing = UpdateSchedule(self.params.pace_after_decisions, self.params.updates_per_decision)
        self.vocab: Vocabulary | None = None
        self.policy: SkillPolicy | None = None
        self.rejections = rejections_of(self)
        if self.params.checkpoint is not None:
            self.policy = SkillPolicy.from_file(self.params.checkpoint)  # CheckpointError names a bad file
            self.get_logger().info(f"weights v{self.policy.version} from {self.params.checkpoint}")
        self.skill_pub = self.create_publisher(Int32, "skill_id", STREAM_QOS)
        self.skill_msg = Int32()
        # Relative: each rollout worker's transitions are on its own namespace's topic.
        self.transition_pub = self.create_publisher(Float64MultiArray, "transitions", STREAM_QOS)
        self.feed = VocabularyFeed(self, self._fits, self._set_vocabulary, self.params.vocabulary_file)
        self.create_subscription(UInt8MultiArray, "/policy_weights", self._on_weights, LATCHED_QOS)
        subscribe_task_states(self, self._on_state)

    def _fits(self, vocab: Vocabulary) -> str | None:
        """Why ``vocab`` does not fit the weights in use (trained for another number of skills), or None."""
        if self.policy is not None and self.policy.n_actions != len(vocab):
            return f"it has {len(vocab)} skills, the policy's weights (v{self.policy.version}) {self.policy.n_actions}"
        return None

    def _set_vocabulary(self, vocab: Vocabulary | None) -> None:
        # its transition would be learnt under the new vocabulary's meaning of its id
        if vocab is not self.vocab and self.tracker.drop():
            self.get_logger().info("vocabulary changed mid-skill: that skill's transition is not published")
        self.vocab = vocab
        if vocab is None:
            return
        self.get_logger().info(f"vocabulary received: {len(vocab)} skills")
        self._decide_if_due()

    def _obs_misfit(self, policy: SkillPolicy, state: TaskState | None) -> str | None:
        if state is None or policy.obs_dim == len(state.observation):
            return None
        return (f"weights v{policy.version} take {policy.obs_dim} observation values, the task state has "
                f"{len(state.observation)}")

    def _on_weights(self, msg: UInt8MultiArray) -> None:
        try:
            policy = SkillPolicy.from_weights(bytes(msg.data))
        except SasError as err:
            self.rejections.reject("/policy_weights", err)
            return
        if self.vocab is not None and policy.n_actions != len(self.vocab):
            self.rejections.reject("/policy_weights", f"weights v{policy.version} for {policy.n_actions} skills "
                                                      f"(vocabulary has {len(self.vocab)})")
            return
        misfit = self._obs_misfit(policy, self.tracker.last_state)
        if misfit is not None:
            self.rejections.reject("/policy_weights", misfit)
            return
        if not policy.checksummed:
            self.get_logger().warning("/policy_weights without a checksum (a learner older than format 2): used "
                                      "unchecked", once=True)
        self.policy = policy
        self.get_logger().info(f"policy weights v{policy.version}", throttle_duration_sec=10.0)
        self._decide_if_due()  # it may have been waiting for these weights

    def _on_state(self, state: TaskState) -> None:
        if self.policy is not None and (misfit := self._obs_misfit(self.policy, state)) is not None:
            self.get_logger().warning(f"{misfit}: weights dropped, skills drawn at random until weights that fit come")
            self.policy = None
        observed = self.tracker.observe(state)
        if observed.repeated is not None:
            self._publish_skill(observed.repeated)  # repeated state: our choice was lost
            return
        if observed.lost_episode is not None:
            self.get_logger().warning(f"episode {observed.lost_episode} ended unseen; its last skill is dropped",
                                      throttle_duration_sec=1.0)
        if state.done:
            self._log_progress()
        else:
            self._decide_if_due()
        if observed.finished is not None and self.params.publish_transitions:
            # after the decision: in lockstep the whole graph waits for the skill id, the learner does not
            self.transition_pub.publish(transition_msg(observed.finished))

    def _log_progress(self) -> None:
        t, period = self.tracker, self.params.progress_period_episodes
        if period and t.episodes % period == 0:
            weights = f"v{self.policy.version}" if self.policy is not None else "random"
            self.get_logger().info(f"episodes {t.episodes}, successes {t.successes}, env steps {t.env_steps}, "
                                   f"decisions {t.decisions}, policy {weights}")

    def _decide_if_due(self) -> None:
        state = self.tracker.last_state
        if self.vocab is None or state is None or not self.tracker.awaiting:
            return
        if self.skill_pub.get_subscription_count() < self.params.wait_for_subscribers:
            # A choice nobody hears is repeated when the bridge repeats the state, and a
            # recording would then hold it twice. The repeated state brings us back here.
            self.get_logger().info("waiting for subscribers on skill_id", once=True)
            return
        if self.transition_pub.get_subscription_count() < self.params.wait_for_transition_subscribers:
            # Transitions are volatile: those sent before the learner matched never reach it.
            self.get_logger().info("waiting for subscribers on transitions", once=True)
            return
        if self._behind_learner():
            return  # new weights, or the bridge repeating this state, bring us back here
        n_skills = len(self.vocab)
        skill = int(self.rng.integers(n_skills)) if self.policy is None else self._choose(self.policy, state, n_skills)
        self.tracker.decide(state, skill, len(self.vocab.skills[skill].actions))
        self._publish_skill(skill)

    def _choose(self, policy: SkillPolicy, state: TaskState, n_skills: int) -> int:
        """The weights' choice; a uniform draw where the observation gives them no finite logits."""
        with np.errstate(all="ignore"):
            logits = policy.logits(state.observation)
        if not np.isfinite(logits).all():
            self.get_logger().warning("an observation out of the weights' range (non-finite logits): skill drawn at "
                                      "random", throttle_duration_sec=10.0)
            return int(self.rng.integers(n_skills))
        return policy.act_on_logits(logits, deterministic=self.params.deterministic)

    def _publish_skill(self, skill: int) -> None:
        self.skill_msg.data = skill  # one message, reused: in lockstep the graph waits for it
        self.skill_pub.publish(self.skill_msg)

    def _behind_learner(self) -> bool:
        """Pacing: the next decision needs weights of more updates than the learner has sent.

        A rate limiter like Reverb's samples-per-insert: on 2 shared cores the simulator outruns the
        learner by far, and a replay filled faster than it is learned from wastes the env steps.
        """
        needed = self.pacing.due(self.tracker.decisions)
        version = self.policy.version if self.policy is not None else 0
        if version >= needed:
            return False
        self.get_logger().info(f"waiting for the learner: weights v{version}, pacing needs v{needed:.0f}",
                               throttle_duration_sec=10.0)
        return True

    def close(self) -> None:
        t = self.tracker
        self.get_logger().info(f"done: episodes {t.episodes}, successes {t.successes}, env steps {t.env_steps}")


def main(args: list[str] | None = None) -> int:
    return run_node(Policy, args)


if __name__ == "__main__":
    raise SystemExit(main())

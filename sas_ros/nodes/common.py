"""What every sas_ros node shares: typed parameters from a dataclass, QoS profiles, and main()."""

from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.duration import Duration
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64MultiArray, String

from sas_ros.data.rejections import Rejections, bounded
from sas_ros.errors import ConfigError, SasError
from sas_ros.interfaces import LayoutError, TaskState
from sas_ros.nodes.convert import task_state_from, task_states_from
from sas_ros.settings import Setting, build, flat_values, settings_of
from sas_ros.skills import Vocabulary
from sas_ros.skills.switch import VocabularySwitch, describe, parse_refusal, refusal_line, vocabulary_id

P = TypeVar("P")

# Streams run at >= 100 Hz in lockstep: deep queues so bursts are never dropped.
STREAM_QOS = QoSProfile(
    depth=1000,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
# Latched, like robot_description: late joiners get the last message.
LATCHED_QOS = QoSProfile(
    depth=1,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


_ARRAY_TYPES = {
    int: ParameterType.PARAMETER_INTEGER_ARRAY,
    float: ParameterType.PARAMETER_DOUBLE_ARRAY,
    str: ParameterType.PARAMETER_STRING_ARRAY,
    bool: ParameterType.PARAMETER_BOOL_ARRAY,
}
_SCALAR_TYPES = {
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
    bool: ParameterType.PARAMETER_BOOL,
}


_SCALAR_OF_ARRAY = {array: _SCALAR_TYPES[item] for item, array in _ARRAY_TYPES.items()}


def _ros_type(setting: Setting) -> int:
    return (_ARRAY_TYPES if setting.container is not None else _SCALAR_TYPES)[setting.kind]


# ROS parameters cannot be None: the one place where 0 and "" (an empty list) stand for the core's None, "off".
def _off_value(setting: Setting) -> Any:  # noqa: ANN401
    return [] if setting.container is not None else setting.kind()


def _off_word(setting: Setting) -> str:
    return "empty" if setting.container is not None or setting.kind is str else "0"


def to_ros(setting: Setting, value: Any) -> Any:  # noqa: ANN401
    """``value`` as a ROS parameter holds it: None as 0 or "" (or []), a tuple as a list."""
    if value is None:
        return _off_value(setting)
    return list(value) if isinstance(value, list | tuple) else value


def from_ros(setting: Setting, value: Any) -> Any:  # noqa: ANN401
    """A ROS parameter's ``value`` as the setting holds it: 0 or "" (or []) as None where it can be off."""
    if setting.optional and value == _off_value(setting):
        return None
    return value


def _from_parameter(setting: Setting, value: Any) -> Any:  # noqa: ANN401
    """A parameter's value as the setting holds it (an int for a float, a list for an array, None for off)."""
    if setting.container is not None:
        value = [setting.kind(v) for v in value]
    elif setting.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    return setting.check(from_ros(setting, value))


def with_changes(params: P, changes: Sequence[Parameter]) -> P:
    """``params`` with the run-time ``changes`` to its parameters, read as :func:`declare_params` reads them
    (other parameters, such as use_sim_time, are ignored); the dataclass checks raise as on start-up."""
    settings = {setting.name: setting for setting in settings_of(type(params))}
    values = flat_values(params)
    values.update({c.name: _from_parameter(settings[c.name], c.value) for c in changes if c.name in settings})
    return build(type(params), values)  # type: ignore[no-any-return]


def ros_description(setting: Setting) -> str:
    """The description of the parameter, with what its 0 or "" means where it can be off."""
    return setting.describe(_off_word(setting))


def declare_params(node: Node, params_cls: type[P]) -> P:
    """Declare every setting of ``params_cls`` (:mod:`sas_ros.settings`) as a typed ROS parameter and read
    them once.

    Raises:
        ConfigError: a parameter given on the command line or in a params file
            is not one of this node's, or a value fails the dataclass checks.
    """
    values: dict[str, Any] = {}
    for setting in settings_of(params_cls):
        default = to_ros(setting, setting.default)
        descriptor = ParameterDescriptor(
            name=setting.name,
            type=_ros_type(setting),
            description=ros_description(setting),
            read_only=setting.read_only,
        )
        if descriptor.type in _SCALAR_OF_ARRAY:
            _one_value_as_list(node, setting.name, descriptor.type)
        # An empty list says nothing of its item type: declare the type itself instead.
        initial = Parameter.Type(descriptor.type) if default == [] else default
        try:
            value = node.declare_parameter(setting.name, initial, descriptor).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as err:
            msg = f"node {node.get_name()}: parameter {setting.name}: {err}"
            raise ConfigError(msg) from None
        if value is None:
            value = default
        try:
            values[setting.name] = _from_parameter(setting, value)
        except ConfigError as err:
            msg = f"node {node.get_name()}: parameter {err}"
            raise ConfigError(msg) from None
    unknown = sorted(set(node._parameter_overrides) - set(values) - {"use_sim_time"})  # noqa: SLF001
    if unknown:
        known = ", ".join(sorted(values))
        msg = f"unknown parameter(s) {', '.join(unknown)} for node {node.get_name()}; known: {known}"
        raise ConfigError(msg)
    try:
        return build(params_cls, values)
    except (TypeError, ValueError) as err:
        msg = f"node {node.get_name()}: {err}"
        raise ConfigError(msg) from err


def _one_value_as_list(node: Node, name: str, array_type: int) -> None:
    """Take ``-p bag:=path`` (or ``bag: path`` in a params file) for a list parameter as ``[path]``.

    rclpy refuses a scalar for an array parameter ("expecting type 'STRING_ARRAY'"), where a list
    of one value is what anyone writing it meant."""
    override = node._parameter_overrides.get(name)  # noqa: SLF001 - the values given at start-up
    if override is None:
        return
    given = override.type_.value
    if given == _SCALAR_OF_ARRAY[array_type]:
        value = override.value
    elif array_type == ParameterType.PARAMETER_DOUBLE_ARRAY and given == ParameterType.PARAMETER_INTEGER:
        value = float(override.value)
    else:
        return
    node._parameter_overrides[name] = Parameter(name, Parameter.Type(array_type), [value])  # noqa: SLF001


def rejections_of(node: Node) -> Rejections:
    """The node's count of the messages it refused (made on first use), logged through its logger
    once per cause and then at most once a second; ``run_node`` logs its summary at shutdown."""
    found = getattr(node, "rejections", None)
    if found is None:
        found = node.rejections = Rejections(node.get_logger().error)  # type: ignore[attr-defined]
    return found


def subscribe_task_states(node: Node, on_state: Callable[[TaskState], None]) -> None:
    """Call ``on_state`` with the simulator's states in order, from ``task/state`` (one per message)
    and ``task/state_batch`` (a sim_bridge with ``state_batch``: several per message); a malformed
    message is logged and ignored (:func:`rejections_of`)."""
    rejections = rejections_of(node)

    def subscriber(topic: str, parse: Callable[[Float64MultiArray], list[TaskState]]) -> Callable[[Float64MultiArray], None]:
        def callback(msg: Float64MultiArray) -> None:
            try:
                states = parse(msg)
            except LayoutError as err:
                rejections.reject(topic, err)
                return
            for state in states:
                on_state(state)

        return callback

    node.create_subscription(
        Float64MultiArray, "task/state", subscriber("task/state", lambda m: [task_state_from(m)]), STREAM_QOS,
    )
    node.create_subscription(Float64MultiArray, "task/state_batch", subscriber("task/state_batch", task_states_from),
                             STREAM_QOS)


REFUSED_TOPIC = "/skill_vocabulary/refused"
"""Latched: each node that refused a vocabulary says so here in one line (its latest refusal)."""
# Every refusing node's latched line reaches a late subscriber: room for all of them at once.
REFUSED_QOS = QoSProfile(
    depth=32,
    history=HistoryPolicy.KEEP_LAST,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)


class VocabularyFeed:
    """A node's vocabulary: from ``/skill_vocabulary`` (or a file), checked by ``fits``, and given
    up when another node refuses it (``/skill_vocabulary/refused``, :mod:`sas_ros.skills.switch`).

    Args:
        node: the node, whose logger and rejections it uses.
        fits: why a vocabulary does not fit what the node drives or trains, or None.
        on_change: called with the vocabulary in use whenever it changes (None: there is none).
        vocabulary_file: a file that wins over the topic (read at once; None: the topic).
    """

    def __init__(self, node: Node, fits: Callable[[Vocabulary], str | None],
                 on_change: Callable[[Vocabulary | None], None], vocabulary_file: str | None = None) -> None:
        self.node = node
        self.fits = fits
        self.on_change = on_change
        self.switch = VocabularySwitch()
        self.rejections = rejections_of(node)
        self.name = node.get_fully_qualified_name()
        self.refused_pub = node.create_publisher(String, REFUSED_TOPIC, LATCHED_QOS)
        self.from_file = vocabulary_file is not None
        if vocabulary_file is not None:
            vocab = Vocabulary.load(vocabulary_file)  # SkillVocabError names a bad file
            reason = fits(vocab)
            if reason is not None:
                msg = f"vocabulary_file {vocabulary_file}: {reason}"
                raise ConfigError(msg)
            self.switch.take(vocab, vocabulary_id(Path(vocabulary_file).read_text(encoding="utf-8")))
            on_change(vocab)
            return
        node.create_subscription(String, "/skill_vocabulary", self._on_vocabulary, LATCHED_QOS)
        node.create_subscription(String, REFUSED_TOPIC, self._on_refusal, REFUSED_QOS)

    @property
    def vocab(self) -> Vocabulary | None:
        return self.switch.vocab

    def offer(self, vocab: Vocabulary, vid: str) -> None:
        """Use ``vocab`` unless some node refused it or it does not fit (then refuse it)."""
        if vid == self.switch.vid:
            return  # the same text again
        refusal = self.switch.refusal_of(vid)
        if refusal is not None:
            self.rejections.reject("/skill_vocabulary", f"vocabulary {describe(vocab, vid)} not used: {refusal}")
            return
        reason = self.fits(vocab)
        if reason is not None:
            self.refuse(vocab, vid, reason)
            return
        self.switch.take(vocab, vid)
        self.on_change(vocab)

    def refuse(self, vocab: Vocabulary, vid: str, reason: str) -> None:
        """Refuse ``vocab`` here and tell the graph (one latched line); back to the earlier one if it was in use."""
        if self._refused(vocab, vid, reason):
            self._changed(f"vocabulary {vid} given up")

    def _refused(self, vocab: Vocabulary, vid: str, reason: str) -> bool:
        line = refusal_line(self.name, vocab, vid, reason)
        self.node.get_logger().error(line)
        self.refused_pub.publish(String(data=line))
        return self.switch.refuse(vid, line)

    def recheck(self) -> None:
        """Refuse the vocabulary in use if it no longer fits (what the node drives became known)."""
        vocab, vid = self.switch.vocab, self.switch.vid
        if vocab is not None and vid is not None:
            reason = self.fits(vocab)
            if reason is not None:
                self.refuse(vocab, vid, reason)

    def _on_vocabulary(self, msg: String) -> None:
        try:
            vocab = Vocabulary.from_json(msg.data)
        except SasError as err:
            self.rejections.reject("/skill_vocabulary", err)
            return
        self.offer(vocab, vocabulary_id(msg.data))

    def _on_refusal(self, msg: String) -> None:
        parsed = parse_refusal(msg.data)
        if parsed is None:
            self.rejections.reject(REFUSED_TOPIC, f"not a refusal line ('<node> refused vocabulary <id> ...'): "
                                                  f"{bounded(msg.data, 80)}")
            return
        node, vid = parsed
        if node == self.name or vid in self.switch.refused:
            return
        if self.switch.refuse(vid, bounded(msg.data)):
            self._changed(bounded(msg.data))

    def _changed(self, why: str) -> None:
        # the earlier vocabulary may not fit either (what the node drives changed since it was used)
        while self.switch.vocab is not None and (reason := self.fits(self.switch.vocab)) is not None:
            self._refused(self.switch.vocab, self.switch.vid, reason)  # type: ignore[arg-type]
        vocab, vid = self.switch.vocab, self.switch.vid
        now = "no vocabulary until one that fits arrives" if vocab is None else f"back to vocabulary {describe(vocab, vid)}"  # type: ignore[arg-type]
        self.node.get_logger().warning(f"{why}: {now}")
        self.on_change(vocab)


def defaults_of(params_cls: type[Any]) -> dict[str, Any]:
    """Default value of every parameter, as ROS holds it (what config/<node>.yaml documents)."""
    return {setting.name: to_ros(setting, setting.default) for setting in settings_of(params_cls)}


EXECUTOR_ENV = "SAS_ROS_EXECUTOR"


def make_executor(required: str | None = None, context: rclpy.context.Context | None = None) -> rclpy.executors.Executor:
    """The executor a node spins in: ``required`` where the node needs one kind, else ``SAS_ROS_EXECUTOR``,
    ``events`` (the default) or ``single``.

    ``events`` is rclpy's EventsExecutor: it takes each message in arrival order and costs ~100 µs
    less per delivery than the SingleThreadedExecutor, which rebuilds its wait set on every spin
    (1.7x the per-step lockstep throughput here, docs/benchmarks.md). It is still marked
    experimental in rclpy, and it cannot call a callback that takes a ``MessageInfo`` (rclpy
    raises SystemError), so a node that needs one requires ``single``.
    """
    kind = required or os.environ.get(EXECUTOR_ENV, "events")
    if kind == "events":
        from rclpy.experimental import EventsExecutor  # noqa: PLC0415 - experimental: loaded only when chosen

        return EventsExecutor(context=context)
    if kind == "single":
        return rclpy.executors.SingleThreadedExecutor(context=context)
    msg = f"{EXECUTOR_ENV}={kind!r}: expected 'events' or 'single'"
    raise ConfigError(msg)


# A reliable publisher destroyed before its readers acknowledged drops what they had not got (a
# recorder a second behind loses a run's last skill ids).
ACK_TIMEOUT_S = 5.0
# Longer than any clean teardown here (well under a second); a hung one ends the process after it.
TEARDOWN_TIMEOUT_S = 10.0


def wait_for_readers(node: Node, timeout_s: float = ACK_TIMEOUT_S) -> list[str]:
    """Wait until the readers of every publisher of ``node`` acknowledged all it sent, at most
    ``timeout_s`` in all; the topics still unacknowledged then."""
    deadline = time.monotonic() + timeout_s
    late = []
    for publisher in list(node.publishers):
        remaining_ns = max(round((deadline - time.monotonic()) * 1e9), 0)
        if not publisher.wait_for_all_acked(Duration(nanoseconds=remaining_ns)):
            late.append(publisher.topic_name)
    return late


def destroy_and_shutdown(node: Node | None, timeout_s: float = TEARDOWN_TIMEOUT_S) -> None:
    """Destroy ``node`` and shut rclpy down; a teardown that hangs longer than ``timeout_s`` ends
    the process with every thread's stack on stderr and exit status 1.

    Fast DDS 3 can deadlock deleting a writer while a remote participant leaves
    (ResourceEvent::unregister_timer against the PDP's mutex, eProsima/Fast-DDS#6502): bringup hung
    there for good once, SIGTERM unanswered. faulthandler's watchdog is a C thread, so it fires
    even while the hung call holds the GIL, where no Python thread or signal handler could run.
    """
    faulthandler.dump_traceback_later(timeout_s, exit=True)
    try:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    finally:
        faulthandler.cancel_dump_traceback_later()


def run_node(
    node_factory: Callable[[], Node],
    args: Sequence[str] | None = None,
) -> int:
    """demo_nodes_py-style lifecycle: init, build the node, spin, close cleanly.

    Start-up errors (bad parameter, missing bag...) print one line naming the
    problem and return exit code 2. SIGINT/SIGTERM stop the spin, and the
    node's ``close()`` (if any) runs while the context is still valid, so it
    can flush outputs and wait for reliable publishers to be acknowledged;
    only then does the context shut down.
    """
    args = list(sys.argv if args is None else args)
    stop = threading.Event()

    def request_stop(_signum: int, _frame: object) -> None:
        stop.set()

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node: Node | None = None
    code = 0
    try:
        node = node_factory()
        executor = make_executor(getattr(node, "required_executor", None))
        executor.add_node(node)
        # What start-up built lives as long as the node: out of the collector's sight, a collection
        # walks only what came since (a timer-mode executor's longest pause: 1.4-1.9 ms -> 0.2-0.4 ms).
        gc.freeze()
        finished = getattr(node, "finished", None)  # a Future for nodes that end by themselves
        try:
            while not stop.is_set() and rclpy.ok() and not (finished is not None and finished.done()):
                executor.spin_once(timeout_sec=0.1)  # returns often enough to notice a signal
            if finished is not None and finished.done():
                code = int(finished.result() or 0)
        finally:
            executor.shutdown()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SasError as err:
        name = node.get_name() if node is not None else Path(args[0]).stem
        print(f"[{name}] error: {err}", file=sys.stderr, flush=True)  # noqa: T201 - the logger may be gone
        code = 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            rejections = getattr(node, "rejections", None)
            if rejections is not None:
                node.get_logger().info(rejections.summary())
            unacknowledged = wait_for_readers(node) if rclpy.ok() else []
            if unacknowledged:
                node.get_logger().warning(
                    f"readers of {', '.join(unacknowledged)} had not acknowledged all of it after {ACK_TIMEOUT_S:g} s",
                )
        destroy_and_shutdown(node)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code

"""The engine's live state and commands over iceoryx2 shared memory, from Python.

The engine (``antenna run``) publishes an :class:`AntennaState` every tick on the service
``PREFIX/state`` (``antenna`` by default), the run's metadata on ``PREFIX/meta`` and takes
:class:`AntennaCommand` requests on ``PREFIX/command``. The ctypes structures here mirror the
Rust ``#[repr(C)]`` types field for field; :func:`check_layouts` compares them with the layouts
the compiled engine reports, and iceoryx2 itself refuses a structure whose type name, size or
alignment differs from the publisher's.

>>> with StateSubscriber.open("antenna") as sub:  # doctest: +SKIP
...     for state in sub.wait_for_states(timeout_s=1.0):
...         print(state.tick, state.tip_angles_rad[0])
"""

from __future__ import annotations

import ctypes
import json
import time
from collections.abc import Iterator
from types import TracebackType
from typing import Any, ClassVar

from antenna import _engine

__all__ = [
    "AntennaCommand",
    "AntennaState",
    "CommandClient",
    "CommandError",
    "CommandReply",
    "EngineNotFound",
    "LayoutMismatch",
    "StateSubscriber",
    "check_layouts",
    "STATE_VERSION",
    "COMMAND_VERSION",
]

STATE_VERSION = 3
# Subscribers one engine's state serves (antenna-hw's `MAX_SUBSCRIBERS`).
MAX_SUBSCRIBERS = 16
COMMAND_VERSION = 1

_C = {"f64": ctypes.c_double, "u64": ctypes.c_uint64, "u32": ctypes.c_uint32, "u8": ctypes.c_uint8}


class AntennaState(ctypes.Structure):
    """One tick of the engine (crates/antenna-hw/src/protocol/state.rs documents each field)."""

    _fields_: ClassVar[list[tuple[str, Any]]] = [
        ("version", ctypes.c_uint32),
        ("control_mode", ctypes.c_uint32),
        ("reference_source", ctypes.c_uint32),
        ("controller_fault", ctypes.c_uint32),
        ("tick", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("publish_time_ns", ctypes.c_uint64),
        ("deadline_ns", ctypes.c_uint64),
        ("wake_ns", ctypes.c_uint64),
        ("time_s", ctypes.c_double),
        ("encoder_rad", ctypes.c_double * 2),
        ("force_n", ctypes.c_double * 3),
        ("torque_nm", ctypes.c_double * 3),
        ("limit_switches", ctypes.c_uint32),
        ("sensor_flags", ctypes.c_uint32),
        ("reference_rad", ctypes.c_double * 2),
        ("reference_rate_rad_s", ctypes.c_double * 2),
        ("reference_accel_rad_s2", ctypes.c_double * 2),
        ("motor_reference_rad", ctypes.c_double * 2),
        ("voltage_v", ctypes.c_double * 2),
        ("torque_error_nm", ctypes.c_double * 2),
        ("coupling_torque_nm", ctypes.c_double * 2),
        ("tip_angles_rad", ctypes.c_double * 2),
        ("tip_position_m", ctypes.c_double * 3),
        ("tip_deflection_m", ctypes.c_double * 2),
        ("observed_tip_position_m", ctypes.c_double * 3),
        ("observed_tip_velocity_m_s", ctypes.c_double * 3),
        ("observed_tip_deflection_m", ctypes.c_double * 2),
        ("deflection_bound_m", ctypes.c_double),
        ("detector_signals", ctypes.c_double * 4),
        ("detector_fired", ctypes.c_uint32),
        ("detector_latched", ctypes.c_uint32),
        ("detector_latched_tick", ctypes.c_uint64 * 4),
        ("contact_state", ctypes.c_uint32),
        ("task_phase", ctypes.c_uint32),
        ("task_stop_reason", ctypes.c_uint32),
        ("taps", ctypes.c_uint32),
        ("contact_arc_length_m", ctypes.c_double),
        ("contact_point_m", ctypes.c_double * 3),
        ("contact_tick", ctypes.c_uint64),
        ("command_kind", ctypes.c_uint32),
        ("command_refusal", ctypes.c_uint32),
        ("commands", ctypes.c_uint32),
        ("command_mode", ctypes.c_uint32),
        ("command_id", ctypes.c_uint64),
        ("command_target_rad", ctypes.c_double * 2),
        ("command_duration_s", ctypes.c_double),
        ("fault_flags", ctypes.c_uint32),
        ("safety_fault", ctypes.c_uint32),
        ("sequence_check", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name the Rust publisher gives the payload.

        Returns
        -------
        str
            ``"antenna::AntennaState"``.
        """
        return "antenna::AntennaState"

    def copy(self) -> AntennaState:
        """A copy that outlives the shared-memory sample.

        Returns
        -------
        AntennaState
            The copy.
        """
        c = AntennaState()
        ctypes.memmove(ctypes.byref(c), ctypes.byref(self), ctypes.sizeof(AntennaState))
        return c

    def torn(self) -> bool:
        """Whether the two ends of the sample disagree (it was read while being written).

        Returns
        -------
        bool
            True when ``sequence`` and ``sequence_check`` differ.
        """
        return bool(self.sequence != self.sequence_check)


class AntennaCommand(ctypes.Structure):
    """An operator's command (crates/antenna-hw/src/protocol/command.rs)."""

    _fields_: ClassVar[list[tuple[str, Any]]] = [
        ("version", ctypes.c_uint32),
        ("kind", ctypes.c_uint32),
        ("id", ctypes.c_uint64),
        ("mode", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("target_rad", ctypes.c_double * 2),
        ("duration_s", ctypes.c_double),
    ]

    SET_MODE: ClassVar[int] = 1
    SET_TARGET: ClassVar[int] = 2
    START_TASK: ClassVar[int] = 3
    STOP_TASK: ClassVar[int] = 4
    STOP_MOTORS: ClassVar[int] = 5

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name the Rust service gives the request.

        Returns
        -------
        str
            ``"antenna::AntennaCommand"``.
        """
        return "antenna::AntennaCommand"


class CommandReply(ctypes.Structure):
    """The engine's answer to a command."""

    _fields_: ClassVar[list[tuple[str, Any]]] = [
        ("version", ctypes.c_uint32),
        ("accepted", ctypes.c_uint32),
        ("id", ctypes.c_uint64),
        ("tick", ctypes.c_uint64),
        ("code", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("reason", ctypes.c_uint8 * 112),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name the Rust service gives the reply.

        Returns
        -------
        str
            ``"antenna::CommandReply"``.
        """
        return "antenna::CommandReply"

    def reason_text(self) -> str:
        """The refusal's reason, as text.

        Returns
        -------
        str
            The reason (empty for an accepted command).
        """
        raw = bytes(self.reason)
        return raw.split(b"\0", 1)[0].decode("utf-8", "replace")


class LayoutMismatch(_engine.AntennaError, RuntimeError):
    """A ctypes structure does not match the Rust layout (or a sample's version differs)."""


class EngineNotFound(_engine.IpcError, TimeoutError):
    """No engine publishes (or takes commands) under the prefix within the wait."""


class CommandError(_engine.AntennaError, RuntimeError):
    """A command was refused (``code``, ``reason``) or not answered.

    Parameters
    ----------
    message : str
        What happened.
    code : int, default 0
        The engine's refusal code (0 when it did not answer).
    reason : str, default ""
        The engine's reason.
    """

    def __init__(self, message: str, code: int = 0, reason: str = "") -> None:
        super().__init__(message)
        self.code = code
        self.reason = reason


def _ctypes_layout(structure: type[ctypes.Structure]) -> list[tuple[str, str, int, int]]:
    rows: list[tuple[str, str, int, int]] = []
    fields: list[tuple[str, Any]] = list(structure._fields_)  # type: ignore[arg-type]
    for name, ctype in fields:
        offset = int(getattr(structure, name).offset)
        element: Any = ctype
        count = 1
        if issubclass(ctype, ctypes.Array):
            element, count = ctype._type_, int(ctype._length_)
        kind = next((k for k, c in _C.items() if c is element), str(getattr(element, "__name__", element)))
        rows.append((str(name), kind, count, offset))
    return rows


def check_layouts() -> None:
    """Compare every ctypes structure here with the Rust layout; raise LayoutMismatch if any
    field's name, type, count or offset, or the size or alignment, differs."""
    rust = _engine.layouts()
    structures: tuple[type[AntennaState] | type[AntennaCommand] | type[CommandReply], ...] = (
        AntennaState,
        AntennaCommand,
        CommandReply,
    )
    for structure in structures:
        theirs = rust[structure.__name__]
        problems = []
        if theirs["type_name"] != structure.type_name():
            problems.append(f"type name {theirs['type_name']!r}")
        if theirs["size"] != ctypes.sizeof(structure):
            problems.append(f"size {theirs['size']} (ctypes {ctypes.sizeof(structure)})")
        if theirs["alignment"] != ctypes.alignment(structure):
            problems.append(f"alignment {theirs['alignment']} (ctypes {ctypes.alignment(structure)})")
        ours = _ctypes_layout(structure)
        rust_rows = [tuple(r) for r in theirs["fields"]]
        if ours != rust_rows:
            for a, b in zip(ours, rust_rows, strict=False):
                if a != b:
                    problems.append(f"field {a} but Rust has {b}")
                    break
            if len(ours) != len(rust_rows):
                problems.append(f"{len(ours)} fields, Rust has {len(rust_rows)}")
        expected_version = STATE_VERSION if structure is AntennaState else COMMAND_VERSION
        if theirs["version"] != expected_version:
            problems.append(f"version {theirs['version']} (Python reads {expected_version})")
        if problems:
            raise LayoutMismatch(f"{structure.__name__}: " + "; ".join(problems))


def _iox2() -> Any:
    from antenna.extras import require

    iox2 = require("iceoryx2", extra="live", feature="the live state")

    # iceoryx2 warns that it runs on its default configuration; that is intended.
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    return iox2


def _node(iox2: Any, name: str) -> Any:
    return (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(name))
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )


def _subscriber(iox2: Any, service: str, builder: Any) -> Any:
    """A subscriber of `builder`, or an IpcError naming the service and its limit."""
    try:
        return builder.create()
    except iox2.SubscriberCreateError as e:
        if "ExceedsMaxSupportedSubscribers" in str(e):
            raise _engine.IpcError(
                f"`{service}` serves {MAX_SUBSCRIBERS} subscribers, all of them taken: close one to attach"
            ) from e
        raise _engine.IpcError(f"`{service}`: {e}") from e


class StateSubscriber:
    """A subscriber to an engine's state (and its metadata).

    ``buffer`` samples wait in shared memory between two receives (at most 4096: 4 s at
    1 kHz); when it is full the oldest is overwritten, which :attr:`lost` counts from the
    sequence numbers. A sample whose version differs, or that is torn, raises LayoutMismatch.
    Make one with :meth:`open`.

    Parameters
    ----------
    node, state_service, meta_service, subscriber, meta : object
        The iceoryx2 node, services and ports :meth:`open` creates.
    """

    def __init__(self, node: Any, state_service: Any, meta_service: Any, subscriber: Any, meta: Any) -> None:
        self._node = node
        self._state_service = state_service
        self._meta_service = meta_service
        self._subscriber = subscriber
        self._meta_subscriber = meta
        self._meta: dict[str, Any] | None = None
        self.received = 0
        self.lost = 0
        self._last_sequence: int | None = None

    @classmethod
    def open(cls, prefix: str = "antenna", buffer: int = 1024, wait_s: float = 0.0) -> StateSubscriber:
        """Open the engine's services; wait up to ``wait_s`` for an engine to create them.

        Parameters
        ----------
        prefix : str, default "antenna"
            The services' prefix (``antenna run --prefix``).
        buffer : int, default 1024
            Samples kept between two receives (at most 4096).
        wait_s : float, default 0.0
            How long to wait for an engine (s).

        Returns
        -------
        StateSubscriber
            The subscriber (a context manager).

        Raises
        ------
        LayoutMismatch
            When the published type is not this AntennaState.
        EngineNotFound
            When no engine publishes under ``prefix`` within the wait (a TimeoutError).
        antenna.IpcError
            When every subscriber place of the service is taken.
        """
        check_layouts()
        iox2 = _iox2()
        node = _node(iox2, "antenna_py_subscriber")
        deadline = time.monotonic() + wait_s
        while True:
            try:
                state_service = (
                    node.service_builder(iox2.ServiceName.new(f"{prefix}/state")).publish_subscribe(AntennaState).open()
                )
                meta_service = (
                    node.service_builder(iox2.ServiceName.new(f"{prefix}/meta"))
                    .publish_subscribe(iox2.Slice[ctypes.c_uint8])
                    .open()
                )
                break
            except iox2.PublishSubscribeOpenError as e:
                text = str(e)
                if "IncompatibleTypes" in text or "Incompatible" in text:
                    raise LayoutMismatch(
                        f"{prefix}/state publishes another type than {AntennaState.type_name()} "
                        f"of {ctypes.sizeof(AntennaState)} bytes: {text}"
                    ) from e
                if time.monotonic() >= deadline:
                    raise EngineNotFound(f"no engine publishes under {prefix!r} ({text})") from e
                time.sleep(0.02)
        subscriber = _subscriber(
            iox2, f"{prefix}/state", state_service.subscriber_builder().buffer_size(max(1, min(buffer, 4096)))
        )
        meta = _subscriber(iox2, f"{prefix}/meta", meta_service.subscriber_builder().history_request(1))
        return cls(node, state_service, meta_service, subscriber, meta)

    def __enter__(self) -> StateSubscriber:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Release the subscriber's ports (idempotent)."""
        for port in (self._subscriber, self._meta_subscriber):
            if port is not None:
                port.delete()
        self._subscriber = self._meta_subscriber = None

    def receive(self) -> AntennaState | None:
        """The next state, or None when none is waiting.

        Returns
        -------
        AntennaState or None
            A copy of the state.

        Raises
        ------
        LayoutMismatch
            When the sample's version differs or it is torn.
        """
        sample = self._subscriber.receive()
        if sample is None:
            return None
        state: AntennaState = sample.payload().contents.copy()
        sample.delete()
        if state.version != STATE_VERSION:
            raise LayoutMismatch(f"state version {state.version}; this package reads {STATE_VERSION}")
        if state.torn():
            raise LayoutMismatch(f"torn sample: sequence {state.sequence} but check {state.sequence_check}")
        if self._last_sequence is not None and state.sequence > self._last_sequence + 1:
            self.lost += state.sequence - self._last_sequence - 1
        self._last_sequence = state.sequence
        self.received += 1
        return state

    def drain(self) -> list[AntennaState]:
        """Every state waiting now.

        Returns
        -------
        list of AntennaState
            The states, oldest first.
        """
        out = []
        while (s := self.receive()) is not None:
            out.append(s)
        return out

    def publisher_connected(self) -> bool:
        """Whether an engine still publishes on the service.

        Returns
        -------
        bool
            True while a publisher is attached.
        """
        return bool(self._state_service.dynamic_config.number_of_publishers > 0)

    def meta(self) -> dict[str, Any] | None:
        """The run's metadata, once it has arrived.

        Returns
        -------
        dict or None
            Software version, configuration TOML, backend and start time; None until received.
        """
        if self._meta is None:
            sample = self._meta_subscriber.receive()
            if sample is not None:
                self._meta = json.loads(bytes(sample.payload().as_memory_view()).decode())
                sample.delete()
        return self._meta

    def wait_for_states(self, timeout_s: float = 1.0, poll_s: float = 0.0005) -> Iterator[AntennaState]:
        """States as they arrive, until none has come for ``timeout_s``.

        Parameters
        ----------
        timeout_s : float, default 1.0
            How long a silence ends it (s).
        poll_s : float, default 0.0005
            The sleep between polls (s).

        Yields
        ------
        AntennaState
            Each state received.
        """
        last = time.monotonic()
        while True:
            s = self.receive()
            if s is not None:
                last = time.monotonic()
                yield s
                continue
            if time.monotonic() - last > timeout_s:
                return
            time.sleep(poll_s)


class CommandClient:
    """Sends operator commands to an engine and waits for its reply.

    Make one with :meth:`open`; each command is validated in the engine's tick and refused with
    a code and a reason (:class:`CommandError`) when it cannot be taken.

    Parameters
    ----------
    node, service, client : object
        The iceoryx2 node, service and client port :meth:`open` creates.
    """

    def __init__(self, node: Any, service: Any, client: Any) -> None:
        self._node = node
        self._service = service
        self._client = client
        self._next_id = 1

    @classmethod
    def open(cls, prefix: str = "antenna", wait_s: float = 0.0) -> CommandClient:
        """Open the engine's command service; wait up to ``wait_s`` for an engine to create it.

        Parameters
        ----------
        prefix : str, default "antenna"
            The services' prefix (``antenna run --prefix``).
        wait_s : float, default 0.0
            How long to wait for an engine (s).

        Returns
        -------
        CommandClient
            The client (a context manager).

        Raises
        ------
        LayoutMismatch
            When Python's payloads do not match the engine's.
        EngineNotFound
            When no engine takes commands under ``prefix`` within the wait.
        """
        check_layouts()
        iox2 = _iox2()
        node = _node(iox2, "antenna_py_commander")
        deadline = time.monotonic() + wait_s
        while True:
            try:
                service = (
                    node.service_builder(iox2.ServiceName.new(f"{prefix}/command"))
                    .request_response(AntennaCommand, CommandReply)
                    .open()
                )
                break
            except iox2.RequestResponseOpenError as e:
                if time.monotonic() >= deadline:
                    raise EngineNotFound(f"no engine takes commands under {prefix!r} ({e})") from e
                time.sleep(0.02)
        return cls(node, service, service.client_builder().create())

    def close(self) -> None:
        """Release the client port (idempotent)."""
        if self._client is not None:
            self._client.delete()
            self._client = None

    def __enter__(self) -> CommandClient:
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def send(self, command: AntennaCommand, timeout_s: float = 1.0) -> CommandReply:
        """Send a command and wait for the engine's reply, accepted or not.

        Parameters
        ----------
        command : AntennaCommand
            The command; its version and id are set here.
        timeout_s : float, default 1.0
            How long to wait for the reply (s).

        Returns
        -------
        CommandReply
            The engine's reply.

        Raises
        ------
        CommandError
            When no reply comes within ``timeout_s``.
        """
        command.version = COMMAND_VERSION
        command.id = self._next_id
        self._next_id += 1
        pending = self._client.send_copy(command)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            response = pending.receive()
            if response is not None:
                reply: CommandReply = response.payload().contents
                out = CommandReply()
                ctypes.memmove(ctypes.byref(out), ctypes.byref(reply), ctypes.sizeof(CommandReply))
                response.delete()
                pending.delete()
                return out
            time.sleep(0.0005)
        pending.delete()
        raise CommandError(f"no reply to command {command.id} within {timeout_s} s")

    def _do(self, command: AntennaCommand, timeout_s: float) -> CommandReply:
        reply = self.send(command, timeout_s)
        if not reply.accepted:
            raise CommandError(
                f"command refused (code {reply.code}): {reply.reason_text()}", reply.code, reply.reason_text()
            )
        return reply

    def set_mode(self, mode: str, timeout_s: float = 1.0) -> CommandReply:
        """Switch the control mode (refused while a task runs).

        Parameters
        ----------
        mode : {"motor_only", "complete", "integer"}
            The mode.
        timeout_s : float, default 1.0
            How long to wait for the reply (s).

        Returns
        -------
        CommandReply
            The engine's acceptance.

        Raises
        ------
        antenna.InputError
            On an unknown mode.
        CommandError
            When the engine refuses it or does not answer.
        """
        codes = {"motor_only": 0, "complete": 1, "integer": 2}
        if mode not in codes:
            raise _engine.InputError(f"mode must be one of {sorted(codes)}, got {mode!r}")
        c = AntennaCommand(kind=AntennaCommand.SET_MODE, mode=codes[mode])
        return self._do(c, timeout_s)

    def set_target(
        self, azimuth_rad: float, attitude_rad: float, duration_s: float, timeout_s: float = 1.0
    ) -> CommandReply:
        """Move the tip to a target (refused beyond the travel limits, too fast, or during a task).

        Parameters
        ----------
        azimuth_rad, attitude_rad : float
            The target's tip angles (rad).
        duration_s : float
            How long the move takes (s).
        timeout_s : float, default 1.0
            How long to wait for the reply (s).

        Returns
        -------
        CommandReply
            The engine's acceptance.

        Raises
        ------
        CommandError
            When the engine refuses it or does not answer.
        """
        c = AntennaCommand(kind=AntennaCommand.SET_TARGET, duration_s=duration_s)
        c.target_rad[0], c.target_rad[1] = azimuth_rad, attitude_rad
        return self._do(c, timeout_s)

    def start_task(self, timeout_s: float = 1.0) -> CommandReply:
        """Start the configured exploration task.

        Parameters
        ----------
        timeout_s : float, default 1.0
            How long to wait for the reply (s).

        Returns
        -------
        CommandReply
            The engine's acceptance.

        Raises
        ------
        CommandError
            When the engine refuses it or does not answer.
        """
        return self._do(AntennaCommand(kind=AntennaCommand.START_TASK), timeout_s)

    def stop_task(self, timeout_s: float = 1.0) -> CommandReply:
        """Stop the running exploration task.

        Parameters
        ----------
        timeout_s : float, default 1.0
            How long to wait for the reply (s).

        Returns
        -------
        CommandReply
            The engine's acceptance.

        Raises
        ------
        CommandError
            When the engine refuses it or does not answer.
        """
        return self._do(AntennaCommand(kind=AntennaCommand.STOP_TASK), timeout_s)

    def stop_motors(self, timeout_s: float = 1.0) -> CommandReply:
        """Stop the motors (zero volts); a stop is taken even after a controller fault.

        Parameters
        ----------
        timeout_s : float, default 1.0
            How long to wait for the reply (s).

        Returns
        -------
        CommandReply
            The engine's acceptance.

        Raises
        ------
        CommandError
            When the engine refuses it or does not answer.
        """
        return self._do(AntennaCommand(kind=AntennaCommand.STOP_MOTORS), timeout_s)

"""What a client's message or handshake may hold: the guard's checks, pure functions of a message
(`app.access.guard.MessageGuard` applies them in front of viser's dispatcher), and its one-line logs.

The websocket handshake: a browser's `Origin` must be the page's own origin (`http(s)://` + the
request's `Host`), and that host must be an IP address, `localhost`, this machine's name, or one of
`allowed_hosts`; `allowed_origins` admits a reverse proxy's origin. A client that sends no Origin is
not a browser (a web page cannot omit it) and is let through.
"""

from __future__ import annotations

import asyncio
import dataclasses
import ipaddress
import logging
import math
import socket
from collections.abc import Iterable
from typing import Any, get_args
from urllib.parse import urlsplit

import viser
from viser import _messages

log = logging.getLogger(__name__.rpartition(".")[0] + ".guard")  # (the guard's log, installed or not)

MAX_TEXT = 10_000  # [characters] longest text a client may put in a text input


class Refused(Exception):
    """A client message that no control of the page can produce; the text says why."""


@dataclasses.dataclass(frozen=True)
class GuardLimits:
    """What a client may send besides control values."""

    upload_cap: int = 2 * 1024 * 1024
    """Largest upload accepted [bytes] (a settings file)."""
    recording_cap: int = 128 * 1024 * 1024
    """Largest recording Open recording takes [bytes] (Record's zip of a 20 s run is ~10 MB)."""
    upload_timeout: float = 30.0
    """An upload not finished this long after it started is dropped [s]."""
    allowed_hosts: tuple[str, ...] = ()
    """Host names (besides IP addresses, localhost and this machine's names) the page may be served as."""
    allowed_origins: tuple[str, ...] = ()
    """Origins besides the page's own (a reverse proxy's public URL, say https://lab.example.org)."""
    max_frame: int = 4 * 1024 * 1024
    """Largest websocket frame a client may send [bytes] (viser takes 50 MiB; the page sends < 1 MiB)."""


class Upload:
    """An upload on its way: whose, how large it said it is, until when it may take, how much came."""

    __slots__ = ("client_id", "expires", "received", "size")

    def __init__(self, client_id: int, size: int, expires: float) -> None:
        self.client_id, self.size, self.expires, self.received = client_id, size, expires, 0


def _number(raw: Any, what: str) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise Refused(f"{what} must be a number, got {type(raw).__name__}")
    if not math.isfinite(raw):
        raise Refused(f"{what} must be finite, got {raw!r}")
    return float(raw)


def _clamp(x: float, lo: Any, hi: Any) -> float:
    if lo is not None:
        x = max(x, float(lo))
    if hi is not None:
        x = min(x, float(hi))
    return x


def _as_type_of(current: Any, x: float) -> int | float:
    return round(x) if isinstance(current, int) and not isinstance(current, bool) else x


def sanitize(handle: Any, updates: Any) -> Any:
    """The value a client may set on `handle` from a message's `updates`; raises Refused otherwise.

    Pure: reads the handle's type, current value and props, changes nothing.
    """
    if not isinstance(updates, dict) or set(updates) != {"value"}:
        keys = sorted(map(str, updates)) if isinstance(updates, dict) else type(updates).__name__
        raise Refused(f"a client may set only 'value', not {keys}")
    raw = updates["value"]
    props = handle._impl.props
    if getattr(props, "disabled", False):
        raise Refused("the control is disabled")
    if not getattr(props, "visible", True):
        raise Refused("the control is hidden")
    current = handle._impl.value
    label = getattr(props, "label", "?")
    if isinstance(handle, viser.GuiButtonHandle):
        if raw is not True:
            raise Refused(f"a button click is True, got {raw!r}")
        return True
    if isinstance(handle, viser.GuiCheckboxHandle):
        if not isinstance(raw, bool):
            raise Refused(f"checkbox {label!r} takes true or false, got {raw!r}")
        return raw
    if isinstance(handle, (viser.GuiDropdownHandle, viser.GuiButtonGroupHandle)):
        options = tuple(props.options)
        if not isinstance(raw, str) or raw not in options:
            raise Refused(f"{label!r} has no option {raw!r}")
        return raw
    if isinstance(handle, (viser.GuiSliderHandle, viser.GuiNumberHandle)):
        x = _clamp(_number(raw, repr(label)), getattr(props, "min", None), getattr(props, "max", None))
        return _as_type_of(current, x)
    if isinstance(handle, viser.GuiTextHandle):
        if not isinstance(raw, str) or len(raw) > MAX_TEXT:
            raise Refused(f"text {label!r} takes a string of at most {MAX_TEXT} characters")
        return raw
    vectors = (
        viser.GuiVector2Handle,
        viser.GuiVector3Handle,
        viser.GuiRgbHandle,
        viser.GuiRgbaHandle,
        viser.GuiMultiSliderHandle,
    )
    if isinstance(handle, vectors):
        if not isinstance(raw, (list, tuple)) or len(raw) != len(current):
            raise Refused(f"{label!r} takes {len(current)} numbers")
        lo = getattr(props, "min", None)
        hi = getattr(props, "max", None)
        if isinstance(handle, (viser.GuiRgbHandle, viser.GuiRgbaHandle)):
            lo, hi = 0, 255
        out = []
        for i, (c, r) in enumerate(zip(current, raw)):
            lo_i = lo[i] if isinstance(lo, (list, tuple)) else lo
            hi_i = hi[i] if isinstance(hi, (list, tuple)) else hi
            out.append(_as_type_of(c, _clamp(_number(r, f"{label!r}[{i}]"), lo_i, hi_i)))
        return tuple(out)
    raise Refused(f"a {type(handle).__name__} takes no value from a client")


def check_camera(message: _messages.ViewerCameraMessage) -> None:
    """A camera message's numbers must be finite, of the right lengths, with position != look_at."""
    vectors = {"wxyz": 4, "position": 3, "look_at": 3, "up_direction": 3}
    for name, size in vectors.items():
        value = getattr(message, name)
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise Refused(f"camera {name} must have {size} numbers")
        for x in value:
            _number(x, f"camera {name}")
    for name in ("fov", "near", "far", "image_height", "image_width"):
        _number(getattr(message, name), f"camera {name}")
    if tuple(message.position) == tuple(message.look_at):
        raise Refused("camera position equals its look-at point")


def check_drag(message: _messages.SceneNodeDragMessage) -> None:
    """A drag (a push on an end effector) must name its phase, button and modifier as viser's page
    does, with finite positions: the server's drag dispatch trusts them."""
    if message.phase not in ("start", "update", "end"):
        raise Refused("drag phase must be start, update or end")
    if message.button not in ("left", "middle", "right"):
        raise Refused("unknown drag button")
    if message.modifier is not None and message.modifier not in get_args(_messages.KeyModifier):
        raise Refused("unknown drag modifier")
    if not isinstance(message.name, str) or not (
        message.instance_index is None
        or (isinstance(message.instance_index, int) and not isinstance(message.instance_index, bool))
    ):
        raise Refused("malformed drag target")
    for name, size in (
        ("start_position", 3),
        ("end_position", 3),
        ("start_screen_pos", 2),
        ("end_screen_pos", 2),
    ):
        value = getattr(message, name)
        if not isinstance(value, (list, tuple)) or len(value) != size:
            raise Refused(f"drag {name} must have {size} numbers")
        for x in value:
            _number(x, f"drag {name}")


def _host_name(host_header: str) -> str:
    """The host part of a Host header or of an origin's netloc ('[::1]:8080' -> '::1')."""
    return (urlsplit("//" + host_header).hostname or "").lower()


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


def local_names() -> set[str]:
    """Names this machine answers to without a DNS lookup."""
    return {"localhost", socket.gethostname().lower()}


def check_handshake(headers: Any, limits: GuardLimits, names: Iterable[str]) -> str | None:
    """Why the websocket handshake with these headers is refused, or None if it is accepted."""
    host = headers.get("Host")
    if host is None:
        return "no Host header"
    hostname = _host_name(host)
    extra = {_host_name(urlsplit(o).netloc) for o in limits.allowed_origins}
    known = set(names) | {h.lower() for h in limits.allowed_hosts} | extra
    if not (_is_ip(hostname) or hostname in known):
        return f"Host {host!r} is not a name this server was started for"
    origin = headers.get("Origin")
    if origin is None:
        return None  # not a browser: web pages cannot omit the Origin
    if origin.rstrip("/") in {o.rstrip("/") for o in limits.allowed_origins}:
        return None
    parts = urlsplit(origin)
    if parts.scheme not in ("http", "https") or parts.netloc.lower() != host.lower():
        return f"Origin {origin!r} is not this page's ({host})"
    return None


def one_line_exception(loop: asyncio.AbstractEventLoop, context: dict) -> None:
    """The event loop's exception handler: one line in the log instead of a traceback."""
    exc = context.get("exception")
    detail = f"{type(exc).__name__}: {exc}" if exc is not None else context.get("message", "")
    log.warning("websocket task failed: %s", str(detail)[:300])


class _OneLine(logging.Filter):
    """websockets logs a traceback for a bad handshake or frame; keep one line of it."""

    def filter(self, record: logging.LogRecord) -> bool:
        if record.exc_info and record.exc_info[1] is not None:
            exc = record.exc_info[1]
            cause = exc.__cause__ or exc
            record.msg = f"{record.getMessage()}: {type(cause).__name__}: {cause}"[:300]
            record.args = ()
            record.exc_info = None
            record.exc_text = None
            record.levelno, record.levelname = logging.INFO, "INFO"
        return True


_FILTER = _OneLine()


def quiet_websockets_logs() -> None:
    for name in ("websockets.server", "websockets.asyncio.server"):
        logger = logging.getLogger(name)
        if _FILTER not in logger.filters:
            logger.addFilter(_FILTER)

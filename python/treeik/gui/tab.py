"""One browser tab's connection: its WebSocket, the messages it receives (checked by
``treeik.gui.protocol``, handled one at a time, in order, by the handler registered for their
type), what it sends, and its idle timeout. The run view (``treeik.gui.session.Run``), the Edit
mode (gui/editor.py) and Track mode (gui/track.py) register their handlers on a tab; none of
them imports another."""

from __future__ import annotations

import asyncio
import json
import logging
import time
from collections.abc import Awaitable, Callable
from typing import TYPE_CHECKING, Any

from starlette.websockets import WebSocket, WebSocketDisconnect, WebSocketState

import treeik
from treeik import schema
from treeik._core import ScenarioError, TreeikError
from treeik.gui import exports
from treeik.gui import protocol as P
from treeik.gui.protocol import ProtocolError

if TYPE_CHECKING:
    from treeik.gui.workbench import Workbench

log = logging.getLogger("treeik.gui")


def limits() -> dict[str, Any]:
    """The protocol's bounds, as the page and docs/gui.md show them."""
    return {
        "max_message_chars": P.MAX_MESSAGE_CHARS,
        "max_upload_bytes": P.MAX_UPLOAD_BYTES,
        "max_population": P.MAX_POPULATION,
        "max_angles": P.MAX_ANGLES,  # population x edges angles a run may hold
        "max_edges": P.MAX_EDGES,
        "max_visible": P.MAX_VISIBLE,
        "max_frame_segments": P.MAX_FRAME_SEGMENTS,
        "max_generations": P.MAX_GENERATIONS,
        "max_generations_per_frame": P.MAX_GENERATIONS_PER_FRAME,
        "max_replay_generations": P.MAX_REPLAY_GENERATIONS,
        "max_replay_floats": P.MAX_REPLAY_FLOATS,
        "max_run_generations": P.MAX_RUN_GENERATIONS,
        "max_export_generations": P.MAX_EXPORT_GENERATIONS,
        "max_export_chars": P.MAX_EXPORT_CHARS,
        "max_waiting": P.MAX_WAITING,
    }


async def settle(task: asyncio.Future[Any], what: str) -> None:
    """Wait for ``task`` (cancelled or finished); a failure is logged with its traceback, never
    swallowed. A cancellation or a closed socket is how such a task normally ends."""
    try:
        await task
    except (asyncio.CancelledError, WebSocketDisconnect):
        pass
    except Exception:
        log.exception("treeik gui: %s failed", what)


class Tab:
    """One tab's WebSocket: ``serve`` receives until it closes or idles too long, and each message
    goes to ``handlers[type]``."""

    def __init__(self, ws: WebSocket, bench: Workbench) -> None:
        self.ws = ws
        self.bench = bench
        self.loop = asyncio.get_running_loop()
        self.send_lock = asyncio.Lock()
        self.last_activity = time.monotonic()
        self.handling = False
        #: Fired by a ``stop`` (at once, see ``serve``): every mode's work looks at it.
        self.cancel = schema.core().CancelToken()
        #: The handler of each message type (a mode adds its own).
        self.handlers: dict[str, Callable[[Any], Awaitable[None]]] = {}

    async def send(self, msg: dict[str, Any]) -> None:
        """Send one JSON message (never NaN: ``allow_nan=False``)."""
        await self.send_text(json.dumps(msg, allow_nan=False, separators=(",", ":")))

    async def send_text(self, text: str) -> None:
        """Send one message already encoded as JSON text."""
        async with self.send_lock:
            if self.ws.client_state == WebSocketState.CONNECTED:
                await self.ws.send_text(text)

    async def send_file(self, what: str, filename: str, mime: str, text: str) -> None:
        """Send a file as ``export`` messages: a long one in parts of at most ``P.MAX_EXPORT_CHARS``
        characters (docs/gui.md)."""
        pieces = exports.parts(text, P.MAX_EXPORT_CHARS)
        for i, piece in enumerate(pieces):
            out: dict[str, Any] = {"type": "export", "what": what, "filename": filename, "mime": mime, "text": piece}
            if len(pieces) > 1:
                out.update(part=i, parts=len(pieces))
            await self.send(out)

    async def error(self, message: str, request: str | None = None, field: str | None = None, **extra: Any) -> None:
        """Answer a bad message; the socket stays open."""
        msg: dict[str, Any] = {"type": "error", "message": message}
        if request is not None:
            msg["request"] = request
        if field is not None:
            msg["field"] = field
        msg.update(extra)
        await self.send(msg)

    async def serve(self) -> None:
        """Receive messages until the socket closes or the run is idle too long.

        Messages are handled in order by a separate task (``_dispatch``), so a long generation
        never keeps this loop from noticing a closed socket (the run's cancel token then fires,
        see ``close``) or a ``stop``, which fires the token at once: the engine ends its step at
        the next slice. At most ``P.MAX_WAITING`` messages wait; more are answered with an error."""
        await self.send({"type": "hello", "version": treeik.__version__, "limits": limits()})
        inbox: asyncio.Queue[str] = asyncio.Queue()
        dispatcher = asyncio.create_task(self._dispatch(inbox))
        try:
            while True:
                timeout = self.bench.idle_timeout - (time.monotonic() - self.last_activity)
                receiving = asyncio.ensure_future(self.ws.receive())
                done, _ = await asyncio.wait(
                    {receiving, dispatcher}, timeout=max(timeout, 0.01), return_when=asyncio.FIRST_COMPLETED
                )
                if dispatcher in done:  # it only ends on a failure of the socket (logged by settle below)
                    receiving.cancel()
                    return
                if receiving not in done:
                    receiving.cancel()
                    if self.busy():
                        self.last_activity = time.monotonic()  # working is not idling
                    elif time.monotonic() - self.last_activity >= self.bench.idle_timeout:
                        await self.send({"type": "closed", "reason": "idle"})
                        await self.ws.close(code=1001, reason="idle timeout")
                        return
                    continue
                message = receiving.result()
                if message["type"] == "websocket.disconnect":
                    return
                self.last_activity = time.monotonic()
                text = message.get("text")
                if text is None:
                    await self.error("messages must be JSON text, not binary")
                    continue
                kind = P.peek_type(text)
                # a stop still gets through a full queue (up to twice the bound), so a flood never hides it
                if inbox.qsize() >= P.MAX_WAITING * (2 if kind == "stop" else 1):
                    await self.error(
                        f"too many messages waiting (at most {P.MAX_WAITING} while the run works); this one was dropped",
                        kind,
                    )
                    continue
                if kind == "stop":
                    self.stop_received()
                inbox.put_nowait(text)
        finally:
            dispatcher.cancel()
            await settle(dispatcher, "a tab's message handling")

    async def _dispatch(self, inbox: asyncio.Queue[str]) -> None:
        """Handle the received messages one at a time, in order."""
        while True:
            text = await inbox.get()
            self.handling = True
            try:
                await self.handle(text)
            finally:
                self.handling = False

    def busy(self) -> bool:
        """Whether the tab is working (handling a message; a mode adds its own work): working is not idling."""
        return self.handling

    def abort(self) -> None:
        """The server stops: fire the token (the work under way ends at its next slice)."""
        self.cancel.cancel()

    def stop_received(self) -> None:
        """A ``stop`` arrived: called at once, before the messages waiting ahead of it are handled;
        the token fires, so the running step ends at its next slice."""
        self.cancel.cancel()

    async def handle(self, text: str) -> None:
        """Decode, validate and dispatch one message; every failure becomes an error answer."""
        kind: str | None = None
        try:
            msg = P.decode(text)
            kind = msg.type  # type: ignore[attr-defined]
            await self.handlers[kind](msg)
        except ProtocolError as e:
            await self.error(str(e), kind or e.request, e.field)
        except ScenarioError as e:
            await self.error(str(e), kind, "scenario", line=e.line)
        except TreeikError as e:
            field = getattr(e, "field", None)
            await self.error(str(e), kind, f"params.{field}" if field in schema.parameter_names() else field)
        except (WebSocketDisconnect, asyncio.CancelledError):
            raise
        except Exception as e:  # a bug must not kill the socket: report it and carry on
            log.exception("treeik gui: %s message failed", kind)
            await self.error(f"internal error while handling {kind}: {type(e).__name__}: {e}", kind)

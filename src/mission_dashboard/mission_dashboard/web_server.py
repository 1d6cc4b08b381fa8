# Copyright 2026 Mission Planner Maintainers
# SPDX-License-Identifier: Apache-2.0

"""The dashboard's web server (aiohttp): the page, its live updates, the command endpoint.

Routes: ``GET /`` the page (``static/index.html``), ``GET /static/...`` its script and style,
``GET /api/state`` the mission (:meth:`MissionView.snapshot` JSON), ``GET /api/map`` the
reduced occupancy grid, ``GET /ws`` a websocket that sends ``{"type": "state", ...}`` at
every change (a decision, a status, a command's effect at once; pose-only changes at most one
per ``update_period``) and ``{"type": "map"}`` when the map changes,
and ``POST /api/command`` (JSON body, token in the ``X-Dashboard-Token`` header) answered with
the task server's verdict. The server runs its own asyncio loop in a thread beside the ROS
executor: the node hands it changes with :meth:`DashboardServer.notify` (thread-safe) and
takes commands through ``submit`` (which hands them to the executor's thread). No ROS here.
"""

import asyncio
import html
import json
import math
from pathlib import Path
import threading

from aiohttp import web, WSMsgType

from mission_dashboard.access import TOKEN_HEADER
from mission_dashboard.commands import RequestError

STATIC = Path(__file__).resolve().parent / 'static'
#: Seconds :meth:`DashboardServer.start` waits for the socket to be bound.
START_TIMEOUT = 10.0
#: Seconds one update may take to go out to one page before that page is closed.
SEND_TIMEOUT = 2.0
#: Closes under way (a task the loop holds no reference to may be collected).
_closing = set()
#: What the page may load and run: its own files only (no inline script, no other origin).
SECURITY_HEADERS = {
    'Content-Security-Policy': "default-src 'none'; script-src 'self'; style-src 'self'; "
                               "img-src 'self' data:; connect-src 'self'; "
                               "frame-ancestors 'none'; base-uri 'none'; form-action 'none'",
    'X-Content-Type-Options': 'nosniff',
    'Referrer-Policy': 'no-referrer',
    'Cache-Control': 'no-store',
}


class DashboardServer:
    """The aiohttp application, run in a thread of its own.

    :param gate: an :class:`~mission_dashboard.access.AccessGate` (every command passes it).
    :param page_token: the token written into the page (loopback only), else ''.
    :param snapshot: ``snapshot() -> dict``, the mission for the page.
    :param map_dict: ``map_dict() -> dict | None``, the reduced occupancy grid.
    :param submit: ``submit(body) -> (request, concurrent.futures.Future of Answer)``; raises
        :class:`~mission_dashboard.commands.RequestError` for a request it refuses.
    :param forget: ``forget(future)``: the request's answer is no longer awaited.
    :param answer_timeout: seconds a command waits for the task server's answer.
    :param update_period: least seconds between two state messages to a page.
    """

    def __init__(self, host: str, port: int, *, gate, page_token: str, snapshot, map_dict,
                 submit, forget, answer_timeout: float, update_period: float):
        self._host, self._port = host, port
        self._gate = gate
        self._snapshot, self._map_dict = snapshot, map_dict
        self._submit, self._forget = submit, forget
        self._answer_timeout = answer_timeout
        self._update_period = update_period
        index = (STATIC / 'index.html').read_text()
        self._index = index.replace('{{TOKEN}}', html.escape(page_token, quote=True))
        self._sockets = set()
        self._loop = None
        self._thread = None
        self._ready = threading.Event()
        self._error = None
        self._runner = None
        self._changed = None
        self._urgent = None
        self._stop = None
        self.address = None

    # -- life cycle (called from the node's thread) ------------------------------------------

    def start(self) -> tuple[str, int]:
        """Bind and serve in a new thread; return the bound ``(host, port)``.

        :raises OSError: the address cannot be bound (in use, not on this machine).
        """
        self._thread = threading.Thread(target=self._run, name='dashboard-web', daemon=True)
        self._thread.start()
        if not self._ready.wait(START_TIMEOUT):
            raise OSError(f'the web server did not bind {self._host}:{self._port} within '
                          f'{START_TIMEOUT:g} s')
        if self._error is not None:
            self._thread.join()
            raise self._error
        return self.address

    def notify(self, urgent: bool = False) -> None:
        """Tell the pages the mission changed (any thread; changes are coalesced).

        :param urgent: send at once (a decision, a status); else within ``update_period``.
        """
        loop = self._loop
        event = self._urgent if urgent else self._changed
        if loop is None or event is None or loop.is_closed() or event.is_set():
            return
        try:
            loop.call_soon_threadsafe(event.set)
        except RuntimeError:    # the loop closed between the check and the call
            pass

    def stop(self) -> None:
        """Close every page's socket, stop serving and join the thread."""
        loop = self._loop
        if loop is not None and self._stop is not None and not loop.is_closed():
            try:
                loop.call_soon_threadsafe(self._stop.set)
            except RuntimeError:
                pass
        if self._thread is not None:
            self._thread.join(timeout=10.0)
        self._thread = None

    # -- the loop's thread -------------------------------------------------------------------

    def _run(self) -> None:
        loop = asyncio.new_event_loop()
        asyncio.set_event_loop(loop)
        try:
            try:
                loop.run_until_complete(self._serve())
            except OSError as exc:
                self._error = exc
                self._ready.set()
                return
            self._ready.set()
            loop.run_until_complete(self._until_stopped())
        finally:
            self._loop = None
            loop.close()

    async def _serve(self) -> None:
        self._changed, self._urgent, self._stop = asyncio.Event(), asyncio.Event(), asyncio.Event()
        app = web.Application(middlewares=[_security_headers])
        app.add_routes([web.get('/', self._page), web.get('/api/state', self._state),
                        web.get('/api/map', self._map), web.get('/ws', self._websocket),
                        web.post('/api/command', self._command),
                        web.static('/static', STATIC, show_index=False)])
        self._runner = web.AppRunner(app, access_log=None, handle_signals=False)
        await self._runner.setup()
        try:
            await web.TCPSite(self._runner, self._host, self._port).start()
        except OSError:
            await self._runner.cleanup()
            raise
        address = self._runner.addresses[0]
        self.address = (address[0], int(address[1]))
        self._loop = asyncio.get_running_loop()

    async def _until_stopped(self) -> None:
        broadcaster = asyncio.create_task(self._broadcast())
        await self._stop.wait()
        broadcaster.cancel()
        for ws in list(self._sockets):
            await ws.close(code=1001, message=b'dashboard stopped')
        await self._runner.cleanup()

    async def _broadcast(self) -> None:
        map_version = None
        loop = asyncio.get_running_loop()
        sent = -math.inf
        while True:
            changed = asyncio.ensure_future(self._changed.wait())
            urgent = asyncio.ensure_future(self._urgent.wait())
            try:
                await asyncio.wait((changed, urgent), return_when=asyncio.FIRST_COMPLETED)
                # Pose-only changes wait out the period since the last send (coalesced); an
                # urgent one ends the wait.
                remaining = sent + self._update_period - loop.time()
                if not self._urgent.is_set() and remaining > 0:
                    await asyncio.wait((urgent,), timeout=remaining)
            finally:
                changed.cancel()
                urgent.cancel()
            self._changed.clear()
            self._urgent.clear()
            sent = loop.time()
            if self._sockets:
                state = self._snapshot()
                messages = [json.dumps({'type': 'state', 'state': state})]
                if state['map_version'] != map_version:
                    map_version = state['map_version']
                    messages.insert(0, json.dumps({'type': 'map', 'map': self._map_dict()}))
                for ws in list(self._sockets):
                    for text in messages:
                        await _send(ws, text)

    # -- handlers ----------------------------------------------------------------------------

    async def _page(self, request):
        return web.Response(text=self._index, content_type='text/html')

    async def _state(self, request):
        return web.json_response(self._snapshot())

    async def _map(self, request):
        return web.json_response(self._map_dict())

    async def _websocket(self, request):
        ws = web.WebSocketResponse(heartbeat=20.0)
        await ws.prepare(request)
        self._sockets.add(ws)
        try:
            await _send(ws, json.dumps({'type': 'map', 'map': self._map_dict()}))
            await _send(ws, json.dumps({'type': 'state', 'state': self._snapshot()}))
            async for msg in ws:
                if msg.type == WSMsgType.ERROR:
                    break
        finally:
            self._sockets.discard(ws)
        return ws

    async def _command(self, request):
        refusal = self._gate.check(request.headers.get(TOKEN_HEADER), request.host,
                                   request.headers.get('Origin'))
        if refusal is not None:
            status, reason = refusal
            return _answer(status, False, reason)
        try:
            body = await request.json()
        except (ValueError, UnicodeDecodeError):
            self._gate.count('malformed')
            return _answer(400, False, 'malformed: the body is not JSON')
        try:
            future = self._submit(body)
        except RequestError as exc:
            self._gate.count(exc.reason)
            return _answer(400, False, f'{exc.reason}: {exc.detail}')
        try:
            answer = await asyncio.wait_for(asyncio.wrap_future(future), self._answer_timeout)
        except asyncio.TimeoutError:
            self._forget(future)
            return _answer(504, False, f'no answer from the task server within '
                                       f'{self._answer_timeout:g} s')
        return web.json_response(answer.to_dict())


def _answer(status: int, accepted: bool, reason: str):
    return web.json_response({'accepted': accepted, 'reason': reason, 'task': -1},
                             status=status)


async def _send(ws, text: str) -> None:
    if ws.closed:
        return
    try:
        # A page that stops reading must not hold up the others: it is closed.
        await asyncio.wait_for(ws.send_str(text), SEND_TIMEOUT)
    except asyncio.TimeoutError:
        # Closed beside the broadcast (a close waits for the page's answer).
        _closing.add(task := asyncio.ensure_future(ws.close(code=1008, message=b'too slow')))
        task.add_done_callback(_closing.discard)
    except (ConnectionError, RuntimeError):
        pass    # the page went away: its handler removes it


@web.middleware
async def _security_headers(request, handler):
    response = await handler(request)
    response.headers.update(SECURITY_HEADERS)
    return response

"""Serving the explorer: a Panel (Bokeh) server on a local address, a fresh `Explorer` per
browser tab sharing one loaded model, started on a thread of its own so that a test (or a
notebook) can drive it and stop it."""

from __future__ import annotations

import asyncio
import collections
import logging
import socket
import threading

from rom import Design
from studies.explorer.explorer import Explorer
from studies.explorer.model import load_model
from studies.explorer.params import ExplorerError

log = logging.getLogger(__name__)
TITLE = "Poppet design explorer"
# A browser's message (an uploaded design file, base64 in JSON) larger than this closes its
# connection; a design file is refused above MAX_FILE_BYTES (studies.explorer.explorer).
MAX_MESSAGE_BYTES = 4 * 1024 * 1024


def free_port(address: str = "127.0.0.1") -> int:
    """A TCP port free on `address` now (the system's pick; another program may take it).

    Parameters
    ----------
    address : str
        The local address to bind.

    Returns
    -------
    int
        The port.

    Examples
    --------
    >>> from studies.explorer.server import free_port
    >>> 0 < free_port() < 65536
    True
    """
    with socket.socket() as s:
        s.bind((address, 0))
        return int(s.getsockname()[1])


class ExplorerServer:
    """The explorer served at http://address:port/ (port 0: a free one).

        server = ExplorerServer(model="default").start()
        server.url          # 'http://127.0.0.1:5006/'
        server.stop()

    model: a registered model's name, or a loaded Workbench (a test's). A name that does not
    load is retried per tab and its error shown there: the exact ROM and physics still work.

    Parameters
    ----------
    model : str or Workbench
        A registered model's name, or a loaded model.
    design : Design, optional
        Every new tab's starting design; default the valve type's nominal.
    port : int
        The port, in [0, 65535]; 0: a free one (`free_port`).
    address : str
        The address served (127.0.0.1: this machine only).
    device : str
        Where the model runs: ``"cpu"``, ``"cuda"`` or ``"auto"``.
    valve : str, optional
        The valve type; default the design's, else the poppet.

    Raises
    ------
    ExplorerError
        A port outside [0, 65535].

    Examples
    --------
    >>> from studies.explorer.server import ExplorerServer
    >>> ExplorerServer(model=None, port=5006).url
    'http://127.0.0.1:5006/'
    >>> server = ExplorerServer(model="default", port=0).start()  # doctest: +SKIP
    >>> server.stop()  # doctest: +SKIP
    """

    def __init__(self, model="default", design: Design | None = None, port: int = 5006,
                 address: str = "127.0.0.1", device: str = "cpu", valve: str | None = None):
        if not 0 <= int(port) <= 65535:
            raise ExplorerError(f"port {port} must be 0 (a free one) to 65535")
        self.model, self.design, self.device, self.valve = model, design, device, valve
        self.address = address
        self.port = int(port) or free_port(address)
        self._wb = None if isinstance(model, str) else model
        self._warned = False
        self._lock = threading.Lock()
        self._ready = threading.Event()
        self._thread: threading.Thread | None = None
        self._server = None
        self._loop = None
        self._error: BaseException | None = None
        self.explorers: collections.deque[Explorer] = collections.deque(maxlen=16)

    @property
    def title(self) -> str:
        valve = self.valve or getattr(self.design, "valve", "poppet")
        return TITLE if valve == "poppet" else f"{valve.capitalize()} design explorer"

    @property
    def url(self) -> str:
        return f"http://{self.address}:{self.port}/"

    def workbench(self):
        """The model the tabs share (loaded once), or None when it does not load (each new
        tab retries, and shows why it failed).

        Returns
        -------
        Workbench or None
            The shared model.
        """
        with self._lock:
            if self._wb is None and isinstance(self.model, str):
                try:
                    self._wb = load_model(self.model, self.device)
                except ExplorerError as exc:
                    (log.debug if self._warned else log.warning)("%s", exc)
                    self._warned = True
            return self._wb

    def page(self):
        """The layout of one new tab (Panel calls this per session).

        Returns
        -------
        panel.viewable.Viewable
            The page's layout (`ExplorerPage.layout`), or an alert saying why the page could
            not be built.
        """
        import panel as pn

        from studies.explorer.app import ExplorerPage

        try:
            explorer = Explorer(self.workbench() or self.model, self.design, self.device,
                                self.valve)
            self.explorers.append(explorer)  # the newest tab's view-model last (tests read it)
            return ExplorerPage(explorer).layout
        except Exception as exc:  # the page says what went wrong, the log has the traceback
            log.exception("explorer: the page could not be built")
            return pn.pane.Alert(f"The explorer could not start: {type(exc).__name__}: {exc}",
                                 alert_type="danger", css_classes=["message"])

    def _origins(self) -> list[str]:
        if self.address in ("0.0.0.0", "::"):  # every interface: pages under any host name
            return ["*"]
        hosts = {self.address, "localhost", "127.0.0.1"}
        return [f"{h}:{self.port}" for h in sorted(hosts)]

    def _run(self) -> None:
        from panel.io.server import get_server
        from tornado.ioloop import IOLoop

        asyncio.set_event_loop(asyncio.new_event_loop())
        loop = IOLoop.current()
        try:
            self._server = get_server({"/": self.page}, port=self.port, address=self.address,
                                      websocket_origin=self._origins(), loop=loop, start=False,
                                      websocket_max_message_size=MAX_MESSAGE_BYTES,
                                      show=False, title=self.title)
            self._server.start()
            self._loop = loop
        except BaseException as exc:  # the port is taken, the address is not ours, ...
            self._error = exc
            self._ready.set()
            return
        self._ready.set()
        loop.start()

    def start(self, timeout: float = 60.0) -> ExplorerServer:
        """Start serving (returns once the port is bound); an OSError if it cannot be.

        Parameters
        ----------
        timeout : float
            How long to wait for the server to bind [s].

        Returns
        -------
        ExplorerServer
            This server, serving at `url`.

        Raises
        ------
        OSError
            The port is taken, or the address is not this machine's.
        TimeoutError
            The server did not start within `timeout`.
        """
        self._thread = threading.Thread(target=self._run, name="explorer-server", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise TimeoutError(f"the explorer server did not start within {timeout:g} s")
        if self._error is not None:
            exc = self._error
            if isinstance(exc, OSError):
                raise OSError(exc.errno, f"cannot serve on {self.address}:{self.port}: "
                              f"{exc.strerror or exc}") from None
            raise exc
        self.workbench()  # load it now, not on the first tab
        log.info("explorer serving %s", self.url)
        return self

    def wait(self) -> None:
        """Block until the server stops (Ctrl-C raises KeyboardInterrupt here)."""
        while self._thread is not None and self._thread.is_alive():
            self._thread.join(0.5)

    def stop(self) -> None:
        loop, server = self._loop, self._server
        if loop is None:
            return

        def shutdown():
            server.stop()
            loop.stop()
        loop.add_callback(shutdown)
        if self._thread is not None:
            self._thread.join(10)
        self._loop = None


__all__ = ["TITLE", "MAX_MESSAGE_BYTES", "free_port", "ExplorerServer"]

"""The real Rerun viewer, headless, driven from Python: open a recording, show a tab, read what
each view reports, move the time cursor, take screenshots.

Used by the recording's viewer test and by ``scripts/screenshots.py``. It needs a graphics
adapter; on a machine without a GPU, Mesa's software Vulkan one (Debian:
``apt-get install -y mesa-vulkan-drivers``) is enough. Without one the viewer exits on start
and `HeadlessViewer` raises `ViewerUnavailable`.
"""

from __future__ import annotations

import io
import shutil
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planecal.errors import PlanecalError

START_TIMEOUT_S = 20.0
"""How long the viewer may take to answer after it was started [s]."""
LOAD_TIMEOUT_S = 180.0
"""How long a recording may take to load [s] (a 28 MB one: a few seconds here)."""


class ViewerUnavailable(PlanecalError):
    """The viewer could not start here (no ``rerun`` executable, or no graphics adapter)."""


@dataclass(frozen=True)
class ShownView:
    """One view of the blueprint as the viewer last drew it."""

    view_id: str
    view_class: str
    name: str
    visible: bool
    errors: tuple[str, ...]
    warnings: tuple[str, ...]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _running(pid: int | None, psutil) -> bool:
    """Whether the viewer's launcher (the ``rerun`` shim, parent of the viewer) still runs."""
    try:
        return pid is not None and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _rerun_executable() -> str:
    """The ``rerun`` that rerun-sdk installs beside this Python (a venv's bin/), else PATH's."""
    beside = Path(sys.executable).parent / "rerun"
    found = str(beside) if beside.is_file() else shutil.which("rerun")
    if not found:
        raise ViewerUnavailable("no `rerun` executable beside this Python or on PATH "
                                "(it comes with the rerun-sdk package)")
    return found


class HeadlessViewer:
    """A headless Rerun viewer process (1920x1080) on a free local port; a context manager.

    Raises:
        ViewerUnavailable: when the viewer does not answer (it exits at once without a
            graphics adapter).
    """

    def __init__(self):
        import psutil
        import rerun.experimental as rx

        self._client = rx.ViewerClient.spawn(headless=True, port=_free_port(),
                                             hide_welcome_screen=True,
                                             executable_path=_rerun_executable())
        deadline = time.monotonic() + START_TIMEOUT_S
        while True:
            try:
                self.version = self._client.get_state().viewer_version
                return
            except ConnectionError as err:
                if time.monotonic() > deadline or not _running(self._client._pid, psutil):
                    self.close()
                    raise ViewerUnavailable(
                        "the Rerun viewer did not start (no graphics adapter? without a GPU, "
                        "install a software Vulkan one: apt-get install -y mesa-vulkan-drivers)"
                    ) from err
                time.sleep(0.25)

    def __enter__(self) -> HeadlessViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Quit the viewer process (and the launcher above it)."""
        client, self._client = self._client, None
        if client is not None and client._pid is not None:
            client.quit()

    # ---- recordings and blueprints --------------------------------------------------------

    def open(self, path: str | Path, timeout_s: float = LOAD_TIMEOUT_S) -> None:
        """Open a recording (or a blueprint file, .rbl) and wait until it has loaded."""
        self._client.open(str(Path(path).resolve()))
        deadline = time.monotonic() + timeout_s
        while True:
            st = self._client.get_state()
            if not st.loading and st.recordings and all(r.timelines for r in st.recordings):
                return
            if time.monotonic() > deadline:
                raise PlanecalError(f"{path} did not load in the viewer within {timeout_s:g} s")
            time.sleep(0.5)

    def views(self) -> list[ShownView]:
        """Every view of the current blueprint, with the errors and warnings it reported the
        last time it was drawn (a view in a background tab reports nothing)."""
        out = []
        for v in self._client.get_state().views:
            sev = {"error": [], "warning": []}
            for r in v.reports:
                sev.setdefault(r.severity, []).append(r.summary)
            out.append(ShownView(v.view_id, v.view_class, v.name, v.visible,
                                 tuple(sev["error"]), tuple(sev["warning"])))
        return out

    def view(self, name: str) -> ShownView:
        views = self.views()
        for v in views:
            if v.name == name:
                return v
        raise PlanecalError(f"no view named {name!r}; the views: {[v.name for v in views]}")

    def show(self, name: str, settle_s: float = 1.0, widen: float | None = None) -> None:
        """Bring the view or container named ``name`` to the front: every tab on the way to it
        becomes the active one; with ``widen``, every row or column on the way gets that many
        shares of its container (the others one each)."""
        bp = self._client.get_blueprint()
        doc = bp.blueprint
        named = [k for k, v in doc.items() if _display_name(v) == name]
        if not named:
            raise PlanecalError(f"no view or container named {name!r} in the blueprint")
        parents = {c: k for k, v in doc.items() for c in _contents(v)}
        child = named[0]
        while child in parents:
            parent = parents[child]
            box = doc[parent].get("ContainerBlueprint", {})
            if box.get("container_kind") == "Tabs":
                box["active_tab"] = child
            shares = {"Horizontal": "col_shares", "Vertical": "row_shares"}.get(
                box.get("container_kind"))
            if widen and shares:
                box[shares] = [widen if c == child else 1.0 for c in box["contents"]]
            child = parent
        self._client.set_blueprint(doc, store_id=bp.store_id)
        self.wait_frames(settle_s)

    def layout(self, name: str) -> tuple:
        """The blueprint under the view or container ``name``: ``("view", view_id, name)`` or
        ``(kind, [children...], grid_columns)`` with kind Vertical, Horizontal, Grid or Tabs."""
        doc = self._client.get_blueprint().blueprint
        named = [k for k, v in doc.items() if _display_name(v) == name]
        if not named:
            raise PlanecalError(f"no view or container named {name!r} in the blueprint")

        def node(key: str) -> tuple:
            if key.startswith("/view/"):
                return ("view", key.rsplit("/", 1)[-1], _display_name(doc[key]))
            box = doc[key]["ContainerBlueprint"]
            return (box["container_kind"], [node(c) for c in box.get("contents", [])],
                    box.get("grid_columns"))

        return node(named[0])

    def timelines(self) -> list[str]:
        """The timelines of the active recording."""
        st = self._client.get_state()
        return [t.name for r in st.recordings if r.store_id == st.active_recording
                for t in r.timelines]

    def wait_frames(self, seconds: float = 1.0) -> None:
        """Let the viewer draw a few frames (its reports are those of the last frame)."""
        time.sleep(seconds)
        self._client.take_screenshot(max_size=64)

    # ---- time and pictures ----------------------------------------------------------------

    def set_time(self, timeline: str, *, sequence: int | None = None,
                 seconds: float | None = None) -> None:
        """Pause the time cursor at ``sequence`` (or ``seconds`` on a duration timeline)."""
        if seconds is not None:
            self._client.set_time(timeline, duration=float(seconds), play_state="paused")
        else:
            self._client.set_time(timeline, sequence=int(sequence), play_state="paused")
        self.wait_frames(0.5)

    def screenshot(self, view_id: str | None = None, max_size: int | None = None) -> bytes:
        """A PNG of one view (``view_id``) or of the whole viewer, its longest side at most
        ``max_size`` pixels."""
        return self._client.take_screenshot(view_id, max_size=max_size)

    def transform_graph(self) -> dict:
        """The recording's transform graph at the time cursor (frames and edges)."""
        return self._client.get_transform_graph()


def _display_name(entry: dict) -> str | None:
    for arch in ("ContainerBlueprint", "ViewBlueprint"):
        if arch in entry:
            return entry[arch].get("display_name")
    return None


def _contents(entry: dict) -> list[str]:
    return list(entry.get("ContainerBlueprint", {}).get("contents", []))


def png_pixels(png: bytes) -> np.ndarray:
    """(H, W, C) uint8 pixels of a PNG."""
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))


def roots_of(graph: dict, prefix: str) -> dict[str, str]:
    """For each frame named ``prefix...`` of a transform graph, the root its parent edges lead
    to (``tf#/`` is the world)."""
    parent = {}
    for e in graph.get("edges", []):
        parent.setdefault(e["child"], e["parent"])
    out = {}
    for f in graph.get("frames", []):
        if not f["id"].startswith(prefix):
            continue
        node, seen = f["id"], set()
        while node in parent and node not in seen:
            seen.add(node)
            node = parent[node]
        out[f["id"]] = node
    return out

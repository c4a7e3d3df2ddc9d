"""A Rerun recording stream without Rerun's Python SDK: the few archetypes, components and the
blueprint that logs/rerun_sink.py and logs/live_sink.py log, built as Arrow arrays and handed to
the SDK's native module ``rerun_bindings``.

Why: ``import rerun`` costs ~0.3 s of CPU (its Python layer defines hundreds of attrs classes at
import), more than writing the whole .rrd of a default run, and a warm ``towline simulate`` pays
it on its critical path.  Every archetype the sink logs ends in one call of
``rerun_bindings.log_arrow_msg`` (a dict of component descriptor -> Arrow array), every column
send in ``rerun_bindings.send_arrow_chunk``, and a blueprint is a second stream of such
messages; ``rerun_bindings`` and pyarrow import in ~0.05 s.  Here the same calls are made with
the same descriptors and arrays as the SDK's archetypes make them (tests/test_rrd_native.py
records both and compares them, call by call, for the SDK installed), so the recording is the
one the SDK would write.

    rec = Stream.recording("towline")           # rr.RecordingStream("towline")
    rec.save(path, blueprint_storage("towline", layout))   # logs/rerun_sink.py LAYOUT
    rec.log("run_info", {descriptor("TextDocument", "text", "Text"): texts(["..."])},
            static=True)                        # rec.log("run_info", rr.TextDocument("..."))
    rec.send_columns(entity, indexes=[...], columns=[...])   # as rr.RecordingStream's
"""

from __future__ import annotations

import os
import uuid

import pyarrow as pa


class _Bindings:
    """``rerun_bindings``, imported at first use: Rerun's native module sets up its logging from
    RUST_LOG when it loads (logs/live_sink.py quiet_rerun_logs sets it first)."""

    def __getattr__(self, name):
        import rerun_bindings

        return getattr(rerun_bindings, name)


B = _Bindings()

_ARCH = "rerun.archetypes."
_BP_ARCH = "rerun.blueprint.archetypes."
_COMP = "rerun.components."
_BP_COMP = "rerun.blueprint.components."


def _fixed(inner, n: int):
    return pa.list_(pa.field("item", inner, nullable=False), n)


#: Arrow types of the components logged (rerun.components.X._ARROW_DATATYPE)
VEC3 = _fixed(pa.float32(), 3)  # Position3D, Translation3D
QUAT = _fixed(pa.float32(), 4)  # RotationQuat
LINE_STRIP3D = pa.list_(pa.field("item", VEC3, nullable=False))
VIEW_COORDINATES = _fixed(pa.uint8(), 3)
UUID_TYPE = _fixed(pa.uint8(), 16)

#: rerun.ViewCoordinates.RIGHT_HAND_Y_UP (x right, y up, z back: Rerun's ViewDir codes)
RIGHT_HAND_Y_UP = (3, 1, 6)


def descriptor(archetype: str, field: str, component_type: str | None = None):
    """The ComponentDescriptor of ``archetype``'s ``field`` (archetype: 'Points3D', or
    'blueprint.ViewBlueprint'; component_type: 'Position3D' (rerun.components), or a full
    dotted name)."""
    if archetype.startswith("blueprint."):
        short, full = archetype.split(".", 1)[1], _BP_ARCH + archetype.split(".", 1)[1]
    else:
        short, full = archetype, _ARCH + archetype
    ctype = None if component_type is None else (
        component_type if "." in component_type else _COMP + component_type)
    return B.ComponentDescriptor(f"{short}:{field}", archetype=full, component_type=ctype)


def color(rgb) -> int:
    """(r, g, b[, a]) 0-255 -> Rerun's packed colour 0xRRGGBBAA (alpha 255 by default)."""
    r, g, b, *a = (int(x) for x in rgb)
    return (r << 24) | (g << 16) | (b << 8) | (a[0] if a else 255)


def colors(rgbs) -> pa.Array:
    return pa.array([color(c) for c in rgbs], pa.uint32())


def texts(xs) -> pa.Array:
    return pa.array([str(x) for x in xs], pa.utf8())


_registered = False


def _register_process_hooks() -> None:
    """What ``import rerun`` registers: a clean shutdown of Rerun's threads at exit, and a
    clean-up in a forked child (when the SDK is imported too, it has done the same)."""
    global _registered
    if _registered:
        return
    _registered = True
    import atexit

    atexit.register(B.shutdown)
    if hasattr(os, "register_at_fork"):
        os.register_at_fork(after_in_child=B.cleanup_if_forked_child)


class Stream:
    """A recording stream (rr.RecordingStream's methods the sinks use, over rerun_bindings)."""

    def __init__(self, native):
        self.native = native

    @classmethod
    def recording(cls, application_id: str, recording_id: str | None = None) -> "Stream":
        _register_process_hooks()
        return cls(B.new_recording(application_id=application_id,
                                   recording_id=recording_id or uuid.uuid4().hex,
                                   make_default=False, make_thread_default=False,
                                   default_enabled=True, send_properties=True,
                                   batcher_config=None))

    def save(self, path, default_blueprint=None) -> None:
        B.save(path=str(path), default_blueprint=default_blueprint, recording=self.native,
               write_footer=True)

    def connect_grpc(self, url: str, default_blueprint=None) -> None:
        B.connect_grpc(url, default_blueprint=default_blueprint, recording=self.native)

    def send_recording_name(self, name: str) -> None:
        B.send_recording_name(name, recording=self.native)

    def log(self, entity: str, components: dict, *, static: bool = False) -> None:
        """One row of ``components`` (descriptor -> Arrow array) at ``entity``."""
        B.log_arrow_msg(entity, components=components, static_=static, recording=self.native)

    def send_columns(self, entity: str, indexes, columns) -> None:
        """rr.RecordingStream.send_columns: time columns (timeline_name(), as_arrow_array())
        and component columns (component_descriptor(), as_arrow_array()) of equal length."""
        tl = {i.timeline_name(): i.as_arrow_array() for i in indexes}
        comps = {c.component_descriptor(): c.as_arrow_array() for c in columns}
        n = {len(a) for a in list(tl.values()) + list(comps.values())}
        if len(n) > 1:
            raise ValueError(f"{entity}: columns of different lengths {sorted(n)}")
        B.send_arrow_chunk(entity, timelines=tl, components=comps, recording=self.native)

    def flush(self, timeout_sec: float = 1e38) -> None:
        B.flush(timeout_sec=timeout_sec, recording=self.native)

    def disconnect(self) -> None:
        B.disconnect(recording=self.native)

    def __del__(self):
        # what the SDK's stream does when it is dropped: a non-blocking flush, then a sweep of
        # the recordings nothing refers to any more (they are closed)
        native = self.__dict__.pop("native", None)
        if native is None or native.is_forked_child():
            return
        try:
            B.flush(timeout_sec=0.0, recording=native)
            del native
            B.disconnect_orphaned_recordings()
        except Exception:  # noqa: BLE001 - at interpreter shutdown the module may be gone
            pass


# ------------------------------------------------------------------------------ blueprint
# A layout: ("view", class "3D" | "TimeSeries", origin, name, contents or None) or
# ("container", kind "horizontal" | "vertical", children, column shares or None)
_CONTAINER_KIND = {"tabs": 1, "horizontal": 2, "vertical": 3, "grid": 4}


def _log_part(bp: Stream, part) -> str:
    """Log one view or container (children first, as rerun.blueprint does); its path."""
    if part[0] == "view":
        _, cls, origin, name, contents = part
        path = f"view/{uuid.uuid4()}"
        bp.log(f"{path}/ViewContents", {descriptor(
            "blueprint.ViewContents", "query", _BP_COMP + "QueryExpression"):
            texts(contents or ["$origin/**"])})
        bp.log(path, {
            descriptor("blueprint.ViewBlueprint", "class_identifier", _BP_COMP + "ViewClass"):
                texts([cls]),
            descriptor("blueprint.ViewBlueprint", "display_name", _COMP + "Name"): texts([name]),
            descriptor("blueprint.ViewBlueprint", "space_origin", _BP_COMP + "ViewOrigin"):
                texts([origin])})
        return path
    _, kind, children, shares = part
    paths = [_log_part(bp, c) for c in children]
    cid = uuid.uuid4()
    comps = {
        descriptor("blueprint.ContainerBlueprint", "container_kind", _BP_COMP + "ContainerKind"):
            pa.array([_CONTAINER_KIND[kind]], pa.uint8()),
        descriptor("blueprint.ContainerBlueprint", "contents", _BP_COMP + "IncludedContent"):
            texts(paths)}
    if shares is not None:
        comps[descriptor("blueprint.ContainerBlueprint", "col_shares",
                         _BP_COMP + "ColumnShare")] = pa.array(shares, pa.float32())
    path = f"container/{cid}"
    bp.log(path, comps)
    bp._root = cid
    return path


def blueprint_storage(application_id: str, layout):
    """The default blueprint of ``layout`` as rerun.blueprint.Blueprint(layout,
    collapse_panels=False) makes it: a blueprint stream in memory (for Stream.save /
    connect_grpc)."""
    _register_process_hooks()
    bp = Stream(B.new_blueprint(application_id=application_id, make_default=False,
                                make_thread_default=False, default_enabled=True))
    B.set_time_sequence("blueprint", 0, recording=bp.native)
    _log_part(bp, layout)
    bp.log("viewport", {descriptor("blueprint.ViewportBlueprint", "root_container",
                                   _BP_COMP + "RootContainer"):
                        pa.array([list(bp._root.bytes)], UUID_TYPE)})
    storage = B.memory_recording(recording=bp.native)
    del bp  # flushed and swept as the SDK's blueprint stream is (Stream.__del__)
    return storage

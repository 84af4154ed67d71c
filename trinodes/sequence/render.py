"""
Rendering the frames of a shot
==============================

What the local and the cluster renderers share. A render of frames is planned once
(:class:`ShotPlan`: the graph validated at the first frame, the OCIO config resolved to one name
that every worker loads), prepared once (:func:`prepare_shot`: the track pre-pass and the held
structures of ``fit_structure``, see :mod:`.shot`), then each frame is one :class:`FrameJob` that
any process can run (:func:`render_frame`): the graph travels as its JSON text, never pickled.
Outcomes are gathered into a :class:`ShotResult` by :func:`gather`, which fails the render at the
first bad frame or, with ``skip_bad_frames``, lists it and goes on.

A bad frame is one whose render raised a :class:`~trinodes.errors.TrinodesError` (a missing or
unreadable plate, a frame-dependent parameter out of range): it is reported with the frame named
and is not retried. Anything else (a bug, a lost worker) is the renderer's to retry.

Public API: :class:`FrameJob`, :class:`FrameOutcome`, :class:`ShotResult`, :class:`ShotPlan`,
:class:`PrepareOutcome`, :func:`render_frame`, :func:`prepare_shot`, :func:`gather`,
:func:`skipped_summary`, :func:`with_threads`, :func:`budget`.
"""

from __future__ import annotations

import contextlib
import functools
import os
import time
from dataclasses import dataclass, field, replace

from ..engine import registry
from ..engine.graph import Graph
from ..engine.node import RenderContext
from ..engine.params import FilePath
from ..engine.plan import Plan
from ..errors import FrameError, Issue, TrinodesError, ValidationError
from ..frames import expand_frame, format_frames, has_frame_pattern
from ..nodes.structure import FitStructure
from ..threads import set_threads
from .shot import MODES, node_params
from .substitute import frame_graph
from .track import track_shot

__all__ = ["FrameJob", "FrameOutcome", "ShotResult", "ShotPlan", "PrepareOutcome", "render_frame",
           "prepare_shot", "gather", "skipped_summary", "with_threads", "budget"]


@dataclass(frozen=True)
class FrameJob:
    """Everything a process needs to render one frame (plain, picklable values)."""

    graph_json: str
    source: str | None  # the graph file: relative paths resolve against its folder
    frame: int
    ocio: str | None = None
    context_vars: tuple = ()  # sorted (key, value) pairs
    disk_cache: str | None = None
    threads: int | None = None  # kernel thread budget in the process that renders it
    options: tuple = ()  # further Graph.render options, sorted (name, value) pairs: quality...
    source_date_epoch: str | None = None  # the submitting host's $SOURCE_DATE_EPOCH


@dataclass
class FrameOutcome:
    """What rendering one frame did, or the one-line error of a bad frame."""

    frame: int
    written: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    evaluated: int = 0
    nodes: int = 0
    up_to_date: int = 0
    seconds: float = 0.0
    timings: dict = field(default_factory=dict)
    error: str | None = None


@dataclass
class ShotResult:
    """What a render of frames did.

    ``frames`` were asked for; ``rendered`` rendered, ``skipped`` (frame -> message) did not;
    ``prepared`` are the files of the pre-pass; ``seconds`` is the frames' wall time (without the
    pre-pass, ``prepare_seconds``), so ``fps`` is the rendering rate.
    """

    frames: list = field(default_factory=list)
    rendered: list = field(default_factory=list)
    skipped: dict = field(default_factory=dict)
    written: list = field(default_factory=list)
    prepared: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    timings: dict = field(default_factory=dict)
    node_timings: dict = field(default_factory=dict)
    evaluated: int = 0
    nodes: int = 0
    up_to_date: int = 0
    workers: int = 1
    threads: int = 1
    seconds: float = 0.0
    prepare_seconds: float = 0.0

    @property
    def fps(self) -> float:
        """Frames rendered per second of wall time."""
        return len(self.rendered) / self.seconds if self.seconds > 0 else float("inf")


def budget(threads: int) -> None:
    """Give this process ``threads`` threads: trinodes' kernels and OpenImageIO's file I/O
    (OpenEXR compression), so that workers x threads stays within the cores."""
    import OpenImageIO as oiio


    set_threads(threads)
    oiio.attribute("threads", int(threads))
    oiio.attribute("exr_threads", int(threads))


@functools.lru_cache(maxsize=1)
def _parsed(graph_json: str, source):
    """The graph of a job, parsed once per process (its memory cache then serves every frame)."""
    return Graph.loads(graph_json, source)


def render_frame(job: FrameJob) -> FrameOutcome:
    """Render one frame; a bad frame comes back as an outcome with ``error``, anything else raises.

    Examples
    --------
    >>> import json, tempfile, os
    >>> folder = tempfile.mkdtemp()
    >>> graph = {"trinodes_graph": 1, "nodes": {
    ...     "src": {"op": "pattern", "params": {"width": 4, "height": 2}},
    ...     "out": {"op": "write", "inputs": {"image": "src"}, "params": {"path": "f.####.exr"}}}}
    >>> outcome = render_frame(FrameJob(json.dumps(graph), os.path.join(folder, "g.json"), 7))
    >>> os.path.basename(outcome.written[0]), outcome.error
    ('f.0007.exr', None)
    """
    if job.threads:
        budget(job.threads)
    start = time.perf_counter()
    try:
        graph = frame_graph(_parsed(job.graph_json, job.source), job.frame)
        with _source_date_epoch(job.source_date_epoch):
            result = graph.render(ocio=job.ocio, context_vars=dict(job.context_vars),
                                  frame=job.frame, disk_cache=job.disk_cache, **dict(job.options))
    except TrinodesError as exc:
        return FrameOutcome(job.frame, error=str(exc).splitlines()[0],
                            seconds=time.perf_counter() - start)
    return FrameOutcome(job.frame, list(result.written), list(result.warnings),
                        len(result.evaluated), len(result.keys), len(result.up_to_date),
                        time.perf_counter() - start, dict(result.timings))


@contextlib.contextmanager
def _source_date_epoch(value):
    """``$SOURCE_DATE_EPOCH`` as the submitting host had it, while a frame renders (a kept
    worker process started with another environment); nothing changes when it was unset."""
    if value is None:
        yield
        return
    before = os.environ.get("SOURCE_DATE_EPOCH")
    os.environ["SOURCE_DATE_EPOCH"] = value
    try:
        yield
    finally:
        if before is None:
            os.environ.pop("SOURCE_DATE_EPOCH", None)
        else:
            os.environ["SOURCE_DATE_EPOCH"] = before


@dataclass
class ShotPlan:
    """A validated render of ``frames``: the jobs to run and the pre-pass to run first."""

    graph_json: str
    source: str | None
    frames: list
    ocio: str | None
    context_vars: tuple
    disk_cache: str | None = None
    options: tuple = ()
    bad: tuple = ()  # (frame, message) of frames whose input files are missing or unreadable
    source_date_epoch: str | None = None

    @classmethod
    def make(cls, graph, frames, ocio=None, context_vars=None, disk_cache=None,
             options=None) -> "ShotPlan":
        """Validate ``graph`` at its first frame, check every frame's input files and pin the
        OCIO config every worker loads.

        Raises
        ------
        ValidationError
            No frames, the graph (at the first frame) is invalid, or an output would be the same
            file at every frame.

        Frames whose input files are missing or unreadable are listed in ``bad`` and get no job
        (:meth:`check_inputs` refuses them before the first frame is rendered).
        """
        frames = sorted(set(int(f) for f in frames))
        if not frames:
            raise ValidationError([Issue("--frames", "no frames to render")])
        color = frame_graph(graph, frames[0]).check(ocio=ocio, context_vars=context_vars)
        issues = _shared_output_issues(graph, frames)
        if issues:
            raise ValidationError(issues, graph.path)
        bad = frame_input_problems(graph, frames, color)
        # workers resolve relative paths against the graph's folder, whatever their own folder
        source = os.path.abspath(graph.path or "untitled.json")
        return cls(graph.to_json(), source, frames, color.config_name,
                   tuple(sorted((context_vars or {}).items())),
                   os.path.abspath(disk_cache) if disk_cache else None,
                   tuple(sorted((options or {}).items())), tuple(bad.items()),
                   os.environ.get("SOURCE_DATE_EPOCH"))

    def job(self, frame: int, threads: int | None = None) -> FrameJob:
        return FrameJob(self.graph_json, self.source, frame, self.ocio, self.context_vars,
                        self.disk_cache, threads, self.options, self.source_date_epoch)

    def check_inputs(self, skip_bad_frames: bool = False) -> None:
        """Raise :class:`~trinodes.errors.FrameError` for the first frame whose input files are
        missing or unreadable, unless ``skip_bad_frames`` (those frames are then skipped)."""
        if self.bad and not skip_bad_frames:
            raise FrameError(*self.bad[0])

    def jobs(self, threads: int | None = None) -> list:
        """The jobs of the frames to render (not those in ``bad``)."""
        bad = dict(self.bad)
        return [self.job(f, threads) for f in self.frames if f not in bad]


def frame_input_problems(graph, frames, color) -> dict:
    """``{frame: message}`` of the frames whose input files are missing or whose header does
    not read (each frame's graph planned and its inputs probed), in frame order."""
    problems = {}
    for frame in frames:
        issues = Plan(frame_graph(graph, frame), color, frame=frame).file_issues()
        if issues:
            problems[frame] = str(issues[0])
    return problems


def _output_path(value, frame):
    return expand_frame(value, frame) if has_frame_pattern(value) else value


def _shared_output_issues(graph, frames) -> list:
    """Outputs (file paths of sink nodes) that two frames would both write."""
    if len(frames) < 2:
        return []
    a, b = frame_graph(graph, frames[0]), frame_graph(graph, frames[1])
    issues = []
    for name, nd in a.nodes.items():
        cls = registry.get(nd.op)
        paths = [p.name for p in cls.all_params() if isinstance(p, FilePath)] if cls.sink else []
        first, second = cls.resolve(nd.params), cls.resolve(b.nodes[name].params)
        for param in paths:
            value = first.get(param)
            if value and _output_path(value, frames[0]) == _output_path(second.get(param),
                                                                        frames[1]):
                issues.append(Issue(f"/nodes/{name}/params/{param}", f"every frame would write "
                                    f"{value!r}: name the frame in it (out.####.exr, ${{frame}})"))
    return issues


@dataclass
class PrepareOutcome:
    """Files written and warnings of :func:`prepare_shot`, and how long it took."""

    written: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    seconds: float = 0.0


def _held_nodes(graph) -> list:
    return [name for name, nd in graph.nodes.items() if nd.op == "fit_structure"
            and nd.params.get("mode") == "frames" and nd.params.get("structures")]


def prepare_shot(plan: ShotPlan, threads: int | None = None,
                 skip_bad_frames: bool = False) -> PrepareOutcome:
    """The once-per-shot work before the frames: track pre-pass, held structures kept in files.

    Runs in one process (the local parent, or one cluster task), so every frame then loads the
    same structures. A held structure without a ``structures`` file is fitted by each process
    that needs it instead (once per process).
    """
    if threads:
        budget(threads)
    start = time.perf_counter()
    graph = _parsed(plan.graph_json, plan.source)
    first = frame_graph(graph, plan.frames[0])
    context_vars = dict(plan.context_vars)
    color = first.check(ocio=plan.ocio, context_vars=context_vars)
    tracked = track_shot(graph, plan.frames, color, skip_bad_frames)
    outcome = PrepareOutcome(list(tracked.written), list(tracked.warnings))
    for name in _held_nodes(graph):
        try:
            _hold(first, name, plan.frames[0], color, outcome)
        except TrinodesError as exc:
            if not skip_bad_frames:
                raise
            outcome.warnings.append(f"/nodes/{name}: {str(exc).splitlines()[0]}")
    outcome.seconds = time.perf_counter() - start
    return outcome


def _hold(graph, name, frame, color, outcome) -> None:
    """Fit (or find current in its file) the held structure of ``frames``-mode node ``name``."""
    ctx = RenderContext(color, graph.base_dir, name, frame, graph=graph, written=outcome.written)
    MODES["frames"].structure(FitStructure(), node_params(graph, name), ctx)
    outcome.warnings += [w for w in ctx.warnings if w not in outcome.warnings]


def _merge(shot: ShotResult, outcome: FrameOutcome) -> None:
    shot.rendered.append(outcome.frame)
    shot.written += outcome.written
    shot.warnings += [w for w in outcome.warnings if w not in shot.warnings]
    shot.timings[outcome.frame] = outcome.seconds
    for name, seconds in outcome.timings.items():
        shot.node_timings[name] = shot.node_timings.get(name, 0.0) + seconds
    shot.evaluated += outcome.evaluated
    shot.nodes += outcome.nodes
    shot.up_to_date += outcome.up_to_date


def gather(outcomes, shot: ShotResult, skip_bad_frames=False, progress=None) -> ShotResult:
    """Fold frame outcomes (in any order) into ``shot``.

    Raises
    ------
    FrameError
        At the first bad frame, unless ``skip_bad_frames`` (then it is listed in ``skipped``).
    """
    total = len(shot.frames)
    for done, outcome in enumerate(outcomes, 1):
        if outcome.error is not None:
            if not skip_bad_frames:
                raise FrameError(outcome.frame, outcome.error)
            shot.skipped[outcome.frame] = outcome.error
        else:
            _merge(shot, outcome)
        if progress:
            progress(done, total, f"frame {outcome.frame}")
    shot.rendered.sort()
    shot.written.sort()
    shot.skipped = dict(sorted(shot.skipped.items()))
    return shot


def skipped_summary(shot: ShotResult) -> str:
    """``"3 of 8 frames skipped: 1003,1005-1006"`` (empty when none were)."""
    if not shot.skipped:
        return ""
    return (f"{len(shot.skipped)} of {len(shot.frames)} frames skipped: "
            f"{format_frames(shot.skipped)}")


def with_threads(job: FrameJob, threads: int) -> FrameJob:
    """``job`` with another kernel thread budget."""
    return replace(job, threads=threads)

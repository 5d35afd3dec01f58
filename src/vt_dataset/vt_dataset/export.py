"""Recordings -> one dataset per overlay variant (LeRobot v2.1 or npz), on every core.

Three phases, so that episode indices are contiguous and known before anything is written:

1. *scan* every recording (:func:`~vt_dataset.episode.scan_episode`, in parallel): trajectory,
   joints, contact (and wrench), acceptance, length, frame choice, taxel source;
2. number the accepted episodes in input order and the tasks in first-seen order, then *write*
   each episode (in parallel, one recording per worker): decode each chosen frame once, draw
   every variant through vt_overlay's replay path (:mod:`vt_dataset.overlay_replay`), preprocess
   as the bridge does, and stream into every variant's episode writer;
3. write each dataset's metadata (``meta/*.jsonl``, ``info.json``) in the main process.

Workers rebuild the rig, schema, URDF model and overlay engine from the (picklable) options;
a fresh overlay engine (and taxel normalizer, whose baseline is per recording) per episode keeps
one recording's joint and taxel history out of the next.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from vt_dataset.acceptance import AcceptanceCriteria
from vt_dataset.episode import EpisodeScan, damaged, scan_episode
from vt_dataset.errors import DatasetError
from vt_dataset.frames import RenderReport, render_episode
from vt_dataset.gripper import GripperConfig
from vt_dataset.lerobot.video import VideoOptions
from vt_dataset.lerobot.writer import EpisodeResult, EpisodeWriter, prepare_root, write_meta
from vt_dataset.npz_writer import NpzEpisodeWriter, write_npz_index
from vt_dataset.overlay_replay import ReplayFrames, TaxelSource, recorded_cameras, taxel_source
from vt_dataset.plan import ExportPlan, episode_vectors, make_plan
from vt_dataset.sources import StreamConfig
from vt_msgs_py.bag import bag_info
from vt_msgs_py.errors import VtError
from vt_overlay.kinematics import RobotModel
from vt_overlay.rig import VARIANTS, Rig, load_rig
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS, EeKinematics
from vt_policy_bridge.schemas import load_schema

FORMATS = ('lerobot', 'npz')
_LOG = logging.getLogger('vt.dataset.export')


@dataclasses.dataclass(frozen=True)
class ExportOptions:
    """Everything an export needs, picklable and hashable (workers rebuild their state from it).

    :param rig: rig file (cameras, pads, URDF, joint-state and taxel topics).
    :param schema: observation schema preset or file (vt_policy_bridge).
    :param variants: overlay variants, one dataset each (``none`` = plain images).
    :param scale: per-channel scale file: normalize the raw taxels with it even when the normalized
        topic was recorded (as ``vt-overlay replay --scale``); default: the normalized topic, else
        the raw one with the rig's ``scale_file``.
    :param baseline_samples: subtract the mean of the first K raw samples first (``--baseline-samples``).
    :param fps: control rate override, Hz (default: the schema's ``control_rate_hz``).
    :param taxel_topic: TaxelArray topic override (default: the rig's ``sensor.taxel_topic``).
    :param ee_frame: the URDF frame whose pose is the end effector (the bridge's ``ee_frame``).
    :param ee_pose_topic: a recorded PoseStamped to use instead of forward kinematics.
    :param include_rejected: export episodes that fail the acceptance criterion too.
    :param skip_damaged: leave out recordings read with corrupt chunks skipped (named in
        :attr:`ExportSummary.left_out`) instead of exporting what was left of them.
    """

    rig: str
    schema: str = 'visible_touch_xarm'
    variants: tuple[str, ...] = ('avg_arrow',)
    fmt: str = 'lerobot'
    scale: str | None = None
    baseline_samples: int = 0
    fps: float | None = None
    taxel_topic: str | None = None
    urdf: str | None = None
    ee_frame: str = 'link_tcp'
    arm_joints: tuple[str, ...] = DEFAULT_ARM_JOINTS
    ee_pose_topic: str | None = None
    gripper: GripperConfig = dataclasses.field(default_factory=GripperConfig)
    criteria: AcceptanceCriteria = dataclasses.field(default_factory=AcceptanceCriteria)
    contact_threshold: float = 0.05
    include_rejected: bool = False
    skip_damaged: bool = False
    task: str | None = None
    video: VideoOptions = dataclasses.field(default_factory=VideoOptions)
    robot_type: str = 'xarm7'

    def __post_init__(self) -> None:
        if self.fmt not in FORMATS:
            raise DatasetError(f'format {self.fmt!r} is not one of {", ".join(FORMATS)}')
        unknown = [v for v in self.variants if v not in VARIANTS]
        if unknown or not self.variants:
            raise DatasetError(f'variant(s) {unknown or "(none given)"} not in {", ".join(VARIANTS)}')
        if len(set(self.variants)) != len(self.variants):
            raise DatasetError(f'variants {list(self.variants)} repeat one')
        if self.baseline_samples < 0:
            raise DatasetError(f'baseline samples must be >= 0, got {self.baseline_samples}')


@dataclasses.dataclass
class _Context:
    rig: Rig
    plan: ExportPlan
    streams: StreamConfig
    kinematics: EeKinematics | None
    robot: RobotModel | None


@functools.cache
def context(options: ExportOptions) -> _Context:
    """Rig, schema, plan, streams and kinematics for ``options`` (built once per process)."""
    rig = load_rig(options.rig)
    schema = load_schema(options.schema)
    if options.fps is not None:
        schema = dataclasses.replace(schema, control_rate_hz=float(options.fps))
    plan = make_plan(schema, rig, options.arm_joints)
    rule = functools.partial(_taxel_rule, rig, options.scale, options.baseline_samples, options.taxel_topic)
    streams = StreamConfig(
        joint_state_topic=rig.robot.joint_state_topic, joint_names=dict(rig.robot.joint_names),
        taxel_source=rule, ee_pose_topic=options.ee_pose_topic, gripper=options.gripper,
        contact_threshold=options.contact_threshold,
    )
    kinematics = robot = None
    urdf = Path(options.urdf) if options.urdf else rig.robot.urdf
    if urdf is not None:
        text = urdf.read_text()
        kinematics = EeKinematics(text, urdf.name, rig.robot.base_frame, options.ee_frame, options.arm_joints)
        robot = kinematics.robot  # the same Pinocchio model replay builds from the file
    elif options.ee_pose_topic is None:
        raise DatasetError(f'{options.rig}: the rig has no URDF file (robot_description); pass --urdf')
    return _Context(rig, plan, streams, kinematics, robot)


def _taxel_rule(rig: Rig, scale: str | None, baseline: int, topic: str | None, topics: Sequence[str],
                source: str) -> TaxelSource:
    return taxel_source(rig, topics, source, scale, baseline, topic)


def scan_one(options: ExportOptions, path: str, camera_topics: bool = True) -> EpisodeScan | str:
    """First pass over one recording; a failure comes back as its message (one bad bag never stops the rest).

    :param camera_topics: also compute what the schema's state needs and refuse a recording whose
        taxels cannot be normalized (export); off for ``accept`` and ``stats``, which need only the
        trajectory and contact. Both lay the same control grid, over the span every stream of the
        export covers, the cameras' included (their stamps come from the CDR headers, no image is
        decoded): acceptance counts the steps the export writes.
    """
    try:
        ctx = context(options)
        plan = ctx.plan
        pose = ctx.kinematics.pose if ctx.kinematics is not None else None
        joints = options.arm_joints if pose is not None or (camera_topics and plan.needs_joints) else ()
        return scan_episode(path, ctx.streams, pose, plan.fps, plan.camera_topics,
                            joints, options.criteria, options.task, plan.wrench if camera_topics else None,
                            require_taxels=camera_topics)
    except (VtError, OSError) as exc:
        text = str(exc)
        return text if text.startswith(f'{path}:') else f'{path}: {text}'


@dataclasses.dataclass(frozen=True)
class WriteJob:
    scan: EpisodeScan
    episode_index: int
    index_start: int
    task_index: int


def variant_root(output: str | Path, variant: str) -> Path:
    return Path(output) / variant


def write_one(options: ExportOptions, output: str, job: WriteJob) -> tuple[int, dict[str, EpisodeResult] | str,
                                                                           RenderReport]:
    """Second pass for one episode, into every variant's dataset."""
    report = RenderReport()
    sinks: dict[str, list[Any]] = {}
    try:
        ctx = context(options)
        layout = ctx.plan.layout(options.robot_type)
        scan, length = job.scan, job.scan.acceptance.steps
        for variant in options.variants:
            root = variant_root(output, variant)
            if options.fmt == 'lerobot':
                sink: Any = EpisodeWriter(root, layout, job.episode_index, job.index_start, job.task_index,
                                          scan.task, length, options.video)
            else:
                sink = NpzEpisodeWriter(root, layout, job.episode_index, scan.task, length)
            sinks[variant] = [sink]
        vectors = episode_vectors(scan, ctx.plan, ctx.streams)
        # each camera decoded as the type it has in this recording (a CompressedImage topic may be
        # named freely), as vt-overlay replay does
        rig = recorded_cameras(ctx.rig, bag_info(scan.source).topics, str(scan.source))
        replay = None
        overlays = any(s.overlay for s in ctx.plan.slots) and any(v != 'none' for v in options.variants)
        if overlays or ctx.plan.tac_view:
            if ctx.robot is None:
                raise DatasetError(f'{options.rig}: overlays and the Tac-View need a URDF (--urdf)')
            replay = ReplayFrames(rig, ctx.robot, scan.taxel_source or TaxelSource(None), tac_view=ctx.plan.tac_view)
        report = render_episode(scan, ctx.plan, rig, replay, options.variants, sinks, vectors)
        return job.episode_index, {v: s[0].close() for v, s in sinks.items()}, report
    except (VtError, OSError) as exc:
        for group in sinks.values():
            for sink in group:
                sink.abort()
        message = str(exc)  # most already name the recording; never twice
        return job.episode_index, message if message.startswith(job.scan.source) else f'{job.scan.source}: {message}', report


@dataclasses.dataclass
class ExportSummary:
    """What happened to every input, and where the datasets are."""

    roots: dict[str, Path]
    episodes: list[tuple[str, int]]
    rejected: list[tuple[str, tuple[str, ...]]]
    failed: list[str]
    report: RenderReport
    tasks: list[str]
    #: recordings read with corrupt chunks skipped (:func:`~vt_dataset.episode.damaged`): exported
    #: without what those chunks held
    damaged: list[str] = dataclasses.field(default_factory=list)
    #: the same, left out on request (``skip_damaged``)
    left_out: list[str] = dataclasses.field(default_factory=list)


def _map(fn: Callable[[Any], Any], items: Sequence[Any], jobs: int, desc: str, progress: bool) -> Iterator[Any]:
    bar = tqdm(total=len(items), desc=desc, unit='ep', disable=not progress)
    try:
        if jobs <= 1 or len(items) <= 1:
            for item in items:
                yield fn(item)
                bar.update()
            return
        with multiprocessing.get_context('fork').Pool(min(jobs, len(items))) as pool:
            for result in pool.imap(fn, items):
                yield result
                bar.update()
    finally:
        bar.close()


def scan_all(paths: Sequence[str], options: ExportOptions, jobs: int | None = None, progress: bool = True,
             camera_topics: bool = False) -> list[EpisodeScan | str]:
    """First pass over every recording (in parallel), in input order; failures as messages."""
    jobs = jobs or os.cpu_count() or 1
    scan = functools.partial(scan_one, options, camera_topics=camera_topics)
    return list(_map(scan, list(paths), jobs, 'scan', progress))


def export(paths: Iterable[str | Path], options: ExportOptions, output: str | Path, jobs: int | None = None,
           overwrite: bool = False, progress: bool = True) -> ExportSummary:
    """Export recordings into ``output/<variant>/`` for every variant.

    :param jobs: worker processes (default: every core).
    """
    paths = [str(p) for p in paths]
    jobs = jobs or os.cpu_count() or 1
    ctx = context(options)
    drawn = [v for v in options.variants if v != 'none']
    if drawn and not any(s.overlay for s in ctx.plan.slots):
        _LOG.warning('schema %s reads no overlay topic (its image slots are raw cameras%s): the %s dataset(s) '
                     'get undrawn images', ctx.plan.schema.name, ' or the Tac-View' if ctx.plan.tac_view else '',
                     ', '.join(drawn))
    for variant in options.variants:  # refuse a non-empty output before any work
        root = variant_root(output, variant)
        if not overwrite and root.is_dir() and any(root.iterdir()):
            raise DatasetError(f'{root}: exists and is not empty (use --overwrite to replace it)')
    scans = list(_map(functools.partial(scan_one, options), paths, jobs, 'scan', progress))
    failed = [s for s in scans if isinstance(s, str)]
    good = [s for s in scans if not isinstance(s, str)]
    left_out = damaged([s for s in good if s.skipped_chunks]) if options.skip_damaged else []
    if options.skip_damaged:
        good = [s for s in good if not s.skipped_chunks]
    rejected = [(s.source, s.acceptance.reasons) for s in good if not s.acceptance.accepted]
    chosen = [s for s in good if (s.acceptance.accepted or options.include_rejected) and s.acceptance.steps > 0]
    if not chosen:
        why = failed + left_out + [f'{source}: rejected: {"; ".join(reasons)}' for source, reasons in rejected]
        raise DatasetError('nothing to export: ' + ('; '.join(why) if why else 'no recording given'))
    roots = {v: prepare_root(variant_root(output, v), overwrite) for v in options.variants}
    tasks = list(dict.fromkeys(s.task for s in chosen))
    work, start = [], 0
    for index, scan in enumerate(chosen):
        work.append(WriteJob(scan, index, start, tasks.index(scan.task)))
        start += scan.acceptance.steps
    results: dict[int, dict[str, EpisodeResult]] = {}
    report = RenderReport()
    writer = functools.partial(write_one, options, str(output))
    for index, result, part in _map(writer, work, jobs, 'export', progress):
        report.merge(part)
        if isinstance(result, str):
            failed.append(result)
        else:
            results[index] = result
    if len(results) != len(work):
        raise DatasetError('export failed for: ' + '; '.join(failed[-(len(work) - len(results)):]))
    layout = ctx.plan.layout(options.robot_type)
    for variant, root in roots.items():
        written = [results[i][variant] for i in sorted(results)]
        if options.fmt == 'lerobot':
            write_meta(root, layout, written, tasks)
        else:
            write_npz_index(root, written, layout.fps)
    return ExportSummary(roots, [(s.source, i) for i, s in enumerate(chosen)], rejected, failed, report, tasks,
                         damaged(chosen), left_out)

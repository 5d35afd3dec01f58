"""The direct tactile mode: the sim publishes TaxelArrays itself, without serial or the driver node.

Same topics, units and normalization as the driver (it reuses the driver's
:class:`~vt_sensor_driver.normalization.Normalizer`): ``/vt/taxels/raw`` carries baseline-subtracted
microtesla in chip axes, ``/vt/taxels`` the same divided by the scale file and clipped to [-1, 1];
nothing goes out before the first baseline. Stamps are the sim instant of each sample on the node's
clock (no serial latency to correct). Use it where a pty is not wanted: the event-driven clock of
tests and replays, or a platform without ptys.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vt_msgs_py.convert import numpy_to_taxels
from vt_msgs_py.scale_file import load_scale
from vt_runtime.context import RELIABLE, NodeContext
from vt_sensor_driver.driver_node import NORMALIZED_TOPIC, RAW_TOPIC, TAXEL_ARRAY
from vt_sensor_driver.normalization import Normalizer
from vt_sim.tactile_stream import TactileSample


class DirectTaxelPublisher:
    """Publishes each :class:`TactileSample` as the driver would.

    :param ctx: the sim node's context.
    :param pad_names: pad names in rig order.
    :param taxels: taxels per pad.
    :param counts_to_microtesla: inverse of the simulated chip's counts per microtesla.
    :param baseline_samples: samples averaged into the resting baseline (as the driver's parameter).
    :param scale_file: per-channel scale YAML; empty: only the raw topic is published.
    """

    def __init__(self, ctx: NodeContext, pad_names: Sequence[str], taxels: int, counts_to_microtesla: float,
                 baseline_samples: int = 25, scale_file: str = '') -> None:
        self.pad_names = list(pad_names)
        self.frame_ids = [f'{name}_pad' for name in self.pad_names]
        scale = load_scale(scale_file, self.pad_names, taxels)[1] if scale_file else None
        self.normalizer = Normalizer((len(self.pad_names), taxels, 3), counts_to_microtesla, baseline_samples, scale)
        self._raw = ctx.create_publisher(TAXEL_ARRAY, RAW_TOPIC, RELIABLE)
        self._norm = ctx.create_publisher(TAXEL_ARRAY, NORMALIZED_TOPIC, RELIABLE) if scale is not None else None
        self.published = 0

    def publish(self, sample: TactileSample, stamp_ns: int) -> None:
        """Normalize one sample and publish it (nothing before the first baseline is in place)."""
        raw, normalized = self.normalizer.process(sample.counts.astype(np.float64))
        if raw is None:
            return
        self._raw.publish(numpy_to_taxels(raw, self.pad_names, False, stamp_ns, self.frame_ids))
        if normalized is not None and self._norm is not None:
            self._norm.publish(numpy_to_taxels(normalized, self.pad_names, True, stamp_ns, self.frame_ids))
        self.published += 1

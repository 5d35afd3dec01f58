"""What the fake device "measures": presses on chosen taxels, or a recorded bag played back.

A sample source is any callable ``source(index, t_s) -> (P, N, 3) counts`` (or ``None`` when it
has nothing more to give). :class:`SignalModel` synthesises a resting offset per channel (the
magnet and the earth's field), white noise, and press/release events: a press ramps in, holds
and ramps out (raised-cosine edges) on one taxel, with a share reaching its grid neighbours,
as a fingertip pressing one spot of a magnetic elastomer would. :class:`BagSignal` replays the
``/vt/taxels/raw`` readings of a recording (microtesla back to counts), so a bug seen on the rig
can be reproduced through the whole serial path.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Iterator, Sequence

import numpy as np

#: ``(frame index, seconds since streaming started) -> (P, N, 3) counts`` or ``None`` (exhausted).
SampleSource = Callable[[int, float], np.ndarray | None]


@dataclasses.dataclass(frozen=True)
class Press:
    """One press: ``force`` counts (chip axes) at peak on ``taxel`` of ``pad``.

    :param start_s: when the press begins, seconds after streaming starts.
    :param duration_s: from first touch to release, seconds.
    :param pad: pad index.
    :param taxel: taxel index on that pad.
    :param force: peak counts added on the pressed taxel, (x, y, z).
    """

    start_s: float
    duration_s: float
    pad: int
    taxel: int
    force: tuple[float, float, float]

    def envelope(self, t_s: float) -> float:
        """0 outside the press, 1 while held, raised-cosine ramps over 20 % of the duration."""
        u = (t_s - self.start_s) / self.duration_s
        if u <= 0.0 or u >= 1.0:
            return 0.0
        edge = 0.2
        if u < edge:
            return 0.5 - 0.5 * math.cos(math.pi * u / edge)
        if u > 1.0 - edge:
            return 0.5 - 0.5 * math.cos(math.pi * (1.0 - u) / edge)
        return 1.0


def parse_press(text: str, pad_names: Sequence[str]) -> Press:
    """Parse ``START:DURATION:PAD:TAXEL:FX,FY,FZ`` (PAD a name or an index), e.g. ``1:0.5:left:4:0,0,-800``.

    :raises ValueError: naming the text and the part that is wrong.
    """
    parts = text.split(':')
    if len(parts) != 5:
        raise ValueError(f'press {text!r}: expected START:DURATION:PAD:TAXEL:FX,FY,FZ')
    try:
        start, duration = float(parts[0]), float(parts[1])
        pad = pad_names.index(parts[2]) if parts[2] in pad_names else int(parts[2])
        taxel = int(parts[3])
        force = tuple(float(v) for v in parts[4].split(','))
    except ValueError as error:
        raise ValueError(f'press {text!r}: {error}') from None
    if len(force) != 3:
        raise ValueError(f'press {text!r}: force needs three components, got {len(force)}')
    if not (start >= 0 and duration > 0 and 0 <= pad < len(pad_names)):
        raise ValueError(f'press {text!r}: need START >= 0, DURATION > 0 and a pad of {list(pad_names)}')
    return Press(start, duration, pad, taxel, force)  # type: ignore[arg-type]


def _grid_positions(taxels: int) -> np.ndarray:
    """Taxel (row, col) on a square grid when N is a square, else on a line."""
    cols = math.isqrt(taxels)
    if cols * cols != taxels:
        cols = taxels
    return np.array([(i // cols, i % cols) for i in range(taxels)], dtype=np.float64)


class SignalModel:
    """Synthetic readings in counts.

    :param pads: pad count ``P``.
    :param taxels: taxels per pad ``N``.
    :param presses: the press events (empty: rest only).
    :param noise_counts: standard deviation of the white noise, counts.
    :param offset_counts: the resting offsets are uniform in ±this, counts.
    :param spread: share of a press reaching a taxel one grid pitch away (Gaussian fall-off).
    :param period_s: repeat the press schedule with this period (``None``: play it once).
    :param seed: random seed (offsets and noise), so runs repeat.
    """

    def __init__(self, pads: int, taxels: int, presses: Sequence[Press] = (), noise_counts: float = 2.0,
                 offset_counts: float = 300.0, spread: float = 0.3, period_s: float | None = None,
                 seed: int = 0) -> None:
        for press in presses:
            if not (0 <= press.pad < pads and 0 <= press.taxel < taxels):
                raise ValueError(f'press on pad {press.pad} taxel {press.taxel} is outside {pads} x {taxels}')
        self.shape = (pads, taxels, 3)
        self.presses = tuple(presses)
        self.noise_counts = noise_counts
        self.period_s = period_s
        self._rng = np.random.default_rng(seed)
        self.offsets = np.round(self._rng.uniform(-offset_counts, offset_counts, self.shape))
        grid = _grid_positions(taxels)
        distance2 = ((grid[:, None, :] - grid[None, :, :]) ** 2).sum(axis=2)
        self._weights = np.where(distance2 == 0, 1.0, spread ** distance2)  # (N pressed, N affected)

    @classmethod
    def demo(cls, pads: int, taxels: int, seed: int = 0) -> SignalModel:
        """Every 2 s, press the middle taxel of each pad in turn for 0.8 s (normal and shear)."""
        middle = taxels // 2
        presses = [Press(0.5 + 1.0 * p, 0.8, p, middle, (150.0, -80.0, -900.0)) for p in range(pads)]
        return cls(pads, taxels, presses, period_s=max(2.0, 1.0 * pads + 0.5), seed=seed)

    def __call__(self, index: int, t_s: float) -> np.ndarray:
        """Readings at ``t_s`` seconds, counts, rounded to integers as a chip reports them."""
        t = t_s % self.period_s if self.period_s else t_s
        value = self.offsets.copy()
        for press in self.presses:
            level = press.envelope(t)
            if level:
                value[press.pad] += level * self._weights[press.taxel][:, None] * np.asarray(press.force)
        if self.noise_counts:
            value += self._rng.normal(0.0, self.noise_counts, self.shape)
        return np.round(value)


class BagSignal:
    """Replays the readings of a recording's taxel topic, converted back to counts.

    :param path: a rosbag2 folder or ``.mcap`` file.
    :param counts_to_microtesla: the factor the recording was made with (µT per count).
    :param topic: the TaxelArray topic to replay.
    :param loop: start over at the end instead of stopping.
    :raises BagError: the bag cannot be read.
    :raises ConfigError: naming the topic, when the bag has no TaxelArray topic of that name.
    """

    def __init__(self, path: str | os.PathLike[str], counts_to_microtesla: float = 1.0,
                 topic: str = '/vt/taxels/raw', loop: bool = False) -> None:
        from vt_msgs_py.bag import bag_topics  # a bag reader only when a bag is replayed
        from vt_msgs_py.errors import ConfigError

        self.path = str(path)
        self.factor = counts_to_microtesla
        self.topic = topic
        self.loop = loop
        topics = bag_topics(self.path)  # BagError now, not in the streaming thread, for a bad bag
        if topics.get(topic) is None or topics[topic].msgtype != 'vt_msgs/msg/TaxelArray':
            found = ', '.join(f'{t} ({i.msgtype})' for t, i in topics.items()) or 'no topics'
            raise ConfigError(self.path, topic, f'not a vt_msgs/msg/TaxelArray topic of this bag (it has {found})')
        self._messages: Iterator[np.ndarray] = self._read()
        self.shape: tuple[int, ...] | None = None

    def _read(self) -> Iterator[np.ndarray]:
        from vt_msgs_py.bag import open_bag  # a bag reader only when a bag is replayed
        from vt_msgs_py.convert import taxels_to_numpy

        while True:
            count = 0
            for message in open_bag(self.path, topics=[self.topic]):
                count += 1
                yield taxels_to_numpy(message.decode()).readings / self.factor
            if not self.loop or count == 0:
                return

    def __call__(self, index: int, t_s: float) -> np.ndarray | None:
        reading = next(self._messages, None)
        if reading is not None:
            self.shape = reading.shape
            return np.round(reading)
        return None

"""Camera profiles: what a real camera does to the rendered image, as named, seeded models.

``ideal`` leaves the image as rendered. ``analog-video`` is the paper's camera:
a 2.4 GHz analog wireless link from a 1/4" colour CCD, read by a frame grabber.
``global-shutter`` is a modern machine-vision camera. A ``CameraModel`` is one
camera's state (auto-exposure, the last frame, the latency queue); the renderer
keeps one per camera it renders through (``Renderer(profile=...)`` or the
scene's ``camera_profile``). Applied in this order: exposure gain (lagging),
vignetting, optical blur, CCD noise (read + shot), luma and chroma band limits
(YCrCb, horizontal), field-rate capture, JPEG; then the stream's faults (a
dropped frame repeats the last one, a torn frame takes the rows below a random
line from the last frame, shifted and noisy) and its latency.

Sources of the numbers (docs/sim_camera.md, "Camera profiles", has the working):

- NTSC bands: luminance 4.2 MHz; chroma I 1.3 MHz, Q 0.4 MHz (FCC rules, in
  K. B. Benson, Television Engineering Handbook, pp. 4.60-4.61); most consumer
  receivers band-limit all chroma to about 0.5 MHz. Active line 52.6 us, so on a
  640 px line the pixel clock is 12.2 MHz: a Gaussian of -3 dB at f has
  sigma = 0.1325 / f (cycles per pixel): luma 0.38 px, chroma (0.5 MHz) 3.2 px.
  525 lines, 59.94 fields/s of 262.5 lines: a single field has 240 active lines.
- 1/4" colour CCD board cameras: 330-380 TV lines, S/N 46-50 dB (CCTV camera
  data sheets: "typical 46 dB; 50 dB a small amount of noise"); 48 dB is 1.0
  grey level rms at full scale; the 2.4 GHz FM link adds its own: read noise
  2 grey levels and shot noise sigma^2 = 0.03 I (I in grey levels) give about
  36 dB at mid grey, what such links show in practice.
- Global shutter (a Sony IMX296-class 1/2.9" sensor): read noise about 2 e-,
  full well about 10 ke- (12-bit), so at 8 bits shot noise sigma^2 = 0.0255 I
  and read noise under 0.5 grey levels.
- Vignetting: a small board lens of 60 deg falls off 30-40 % at the corners
  (cos^4 would give 59 % at the 37 deg half diagonal; the lens design recovers
  some); lens distortion k1 = -0.12 (barrel, as 3.6 mm board lenses show) and
  -0.02 for a calibrated machine-vision lens.
- Auto-exposure lag: a first-order lag of 0.3 s (about 9 frames) toward a mean
  grey of 110; JPEG quality 60 for the grabber's MJPEG, 90 for the modern one.
- Dropped and torn frames 1 % each, latency 2 frames (the grabber's buffering):
  assumptions, stated as such; they are stream effects (``stream_faults``).
"""

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import cast

import cv2
import numpy as np
from numpy.typing import NDArray

from sim_camera.errors import CameraError


@dataclass(frozen=True)
class CameraProfile:
    name: str
    exposure_tau_s: float = 0.0  # auto-exposure lag; 0: no auto-exposure
    exposure_target_grey: float = 110.0
    exposure_gain_range: tuple[float, float] = (0.6, 1.6)
    vignetting: float = 0.0  # fractional fall-off at the image corners (quadratic in radius)
    k1: float = 0.0  # radial lens distortion (OpenCV model) on mono frames
    blur_sigma_px: float = 0.0  # optics
    read_noise_grey: float = 0.0  # sigma, 8-bit grey levels
    shot_noise_gain: float = 0.0  # shot noise variance per grey level of signal
    luma_sigma_px: float = 0.0  # horizontal band limit of luma
    chroma_sigma_px: float = 0.0  # horizontal band limit of chroma (Cr, Cb)
    field_rate: bool = False  # one field of every frame, line-doubled (240 lines of 480)
    jpeg_quality: int | None = None
    drop_prob: float = 0.0  # a dropped frame repeats the previous one
    tear_prob: float = 0.0  # a torn frame: the rows below a random line from the previous
    latency_frames: int = 0  # the frame delivered is this many frames old
    frame_rate_hz: float = 30.0  # the frame period when no sim time is given

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise CameraError(f"camera profile {self.name}: {f.name} must be finite")
        if not (0.0 <= self.drop_prob <= 1.0 and 0.0 <= self.tear_prob <= 1.0):
            raise CameraError(f"camera profile {self.name}: probabilities must be in [0, 1]")
        if not 0.0 <= self.vignetting < 1.0:
            raise CameraError(f"camera profile {self.name}: vignetting must be in [0, 1)")

    @property
    def stream_faults(self) -> bool:
        return self.drop_prob > 0 or self.tear_prob > 0 or self.latency_frames > 0

    def without_stream_faults(self) -> "CameraProfile":
        """The same camera with no dropped or torn frames and no latency (for scoring poses
        one at a time: a repeated frame would be another pose's)."""
        return dataclasses.replace(self, drop_prob=0.0, tear_prob=0.0, latency_frames=0)


IDEAL = CameraProfile("ideal")
ANALOG_VIDEO = CameraProfile(
    "analog-video",
    exposure_tau_s=0.3,
    vignetting=0.35,
    k1=-0.12,
    blur_sigma_px=0.6,
    read_noise_grey=2.0,
    shot_noise_gain=0.03,
    luma_sigma_px=0.38,
    chroma_sigma_px=3.2,
    field_rate=True,
    jpeg_quality=60,
    drop_prob=0.01,
    tear_prob=0.01,
    latency_frames=2,
)
GLOBAL_SHUTTER = CameraProfile(
    "global-shutter",
    exposure_tau_s=0.1,
    vignetting=0.1,
    k1=-0.02,
    blur_sigma_px=0.3,
    read_noise_grey=0.5,
    shot_noise_gain=0.0255,
    chroma_sigma_px=0.6,  # demosaicing
    jpeg_quality=90,
)
PROFILES = {p.name: p for p in (IDEAL, ANALOG_VIDEO, GLOBAL_SHUTTER)}


def profile_of(name: "str | CameraProfile") -> CameraProfile:
    if isinstance(name, CameraProfile):
        return name
    p = PROFILES.get(name) if isinstance(name, str) else None
    if p is None:
        raise CameraError(f"camera_profile: must be one of {sorted(PROFILES)}, got {name!r}")
    return p


def _u8(mat: object) -> NDArray[np.uint8]:
    return cast("NDArray[np.uint8]", mat)


class CameraModel:
    """One camera's state under a profile: ``process`` each frame in capture order."""

    def __init__(self, profile: CameraProfile, seed: int = 0) -> None:
        self.profile = profile
        self._rng = np.random.default_rng([seed, 2121])
        self._gain = 1.0
        self._last_time_s: float | None = None
        self._last: tuple[float, NDArray[np.uint8]] | None = None  # (time, frame)
        self._queue: deque[tuple[float, NDArray[np.uint8]]] = deque()
        self._count = 0
        self._vignette: dict[tuple[int, int], NDArray[np.float32]] = {}
        self.last_fault: str | None = None  # "dropped", "torn" or None, of the last frame

    def _vignette_map(self, h: int, w: int) -> NDArray[np.float32]:
        m = self._vignette.get((h, w))
        if m is None:
            yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
            r2 = ((xx - (w - 1) / 2) ** 2 + (yy - (h - 1) / 2) ** 2) / (
                ((w - 1) / 2) ** 2 + ((h - 1) / 2) ** 2
            )
            m = (1.0 - self.profile.vignetting * r2).astype(np.float32)[:, :, None]
            self._vignette[(h, w)] = m
        return m

    def _exposure(self, img: NDArray[np.uint8], time_s: float | None) -> float:
        p = self.profile
        if p.exposure_tau_s <= 0.0:
            return 1.0
        dt = 1.0 / p.frame_rate_hz
        if time_s is not None and self._last_time_s is not None:
            dt = max(0.0, time_s - self._last_time_s)
        self._last_time_s = time_s
        mean = float(img[::8, ::8].mean()) * self._gain  # metered on the exposed image
        lo, hi = p.exposure_gain_range
        wanted = min(hi, max(lo, self._gain * p.exposure_target_grey / max(mean, 1.0)))
        alpha = 1.0 - math.exp(-dt / p.exposure_tau_s)
        gain = self._gain  # this frame's exposure was set before it was metered
        self._gain += alpha * (wanted - self._gain)
        return gain

    def process(self, img: NDArray[np.uint8], time_s: float | None = None) -> NDArray[np.uint8]:
        p = self.profile
        if p is IDEAL or p == IDEAL:
            self.last_fault = None
            return img
        h, w = img.shape[:2]
        out = img.astype(np.float32) * np.float32(self._exposure(img, time_s))
        if p.vignetting > 0.0:
            out *= self._vignette_map(h, w)
        if p.blur_sigma_px > 0.0:
            out = cast("NDArray[np.float32]", cv2.GaussianBlur(out, (0, 0), p.blur_sigma_px))
        if p.read_noise_grey > 0.0 or p.shot_noise_gain > 0.0:
            var = p.read_noise_grey**2 + p.shot_noise_gain * np.maximum(out, 0.0)
            out += np.sqrt(var) * self._rng.standard_normal(out.shape, dtype=np.float32)
        u8 = np.clip(np.rint(out), 0, 255).astype(np.uint8)
        if p.luma_sigma_px > 0.0 or p.chroma_sigma_px > 0.0:
            ycc = _u8(cv2.cvtColor(u8, cv2.COLOR_BGR2YCrCb))
            if p.luma_sigma_px > 0.0:
                ycc[:, :, 0] = _hblur(ycc[:, :, 0], p.luma_sigma_px)
            if p.chroma_sigma_px > 0.0:
                for c in (1, 2):
                    ycc[:, :, c] = _hblur(ycc[:, :, c], p.chroma_sigma_px)
            u8 = _u8(cv2.cvtColor(ycc, cv2.COLOR_YCrCb2BGR))
        if p.field_rate and h >= 2:
            u8[1::2] = u8[0 : h - (h % 2) : 2][: len(u8[1::2])]
        if p.jpeg_quality is not None:
            ok, buf = cv2.imencode(".jpg", u8, [cv2.IMWRITE_JPEG_QUALITY, p.jpeg_quality])
            if ok:
                u8 = _u8(cv2.imdecode(buf, cv2.IMREAD_COLOR))
        return self._stream(u8, time_s)

    def _stream(self, frame: NDArray[np.uint8], time_s: float | None) -> NDArray[np.uint8]:
        """Drops, tears and latency, in time: a frame source that renders on demand (the
        in-process platform: one frame after each hold) has no earlier frame of the same
        view, so the frame itself stands in for it (the vehicle held still)."""
        p = self.profile
        period_s = 1.0 / p.frame_rate_hz
        self._count += 1
        now_s = self._count * period_s if time_s is None else time_s
        recent = (
            self._last is not None
            and self._last[1].shape == frame.shape
            and now_s - self._last[0] <= 1.5 * period_s
        )
        previous = self._last[1] if recent and self._last is not None else frame
        self.last_fault = None
        out = frame
        u = self._rng.random()
        if u < p.drop_prob:
            out, self.last_fault = previous.copy(), "dropped"
        elif u < p.drop_prob + p.tear_prob:
            out, self.last_fault = torn(frame, previous, self._rng), "torn"
        self._last = (now_s, frame)
        if p.latency_frames <= 0:
            return out
        # deliver the newest frame at least latency old, when the queue holds the one due
        latency_s = p.latency_frames * period_s
        self._queue.append((now_s, out))
        while len(self._queue) > 1 and self._queue[1][0] <= now_s - latency_s + 1e-9:
            self._queue.popleft()
        t0, oldest = self._queue[0]
        if t0 <= now_s - latency_s + 1e-9 and now_s - t0 <= latency_s + period_s:
            return oldest
        return out


def torn(
    frame: NDArray[np.uint8], previous: NDArray[np.uint8], rng: np.random.Generator
) -> NDArray[np.uint8]:
    """A frame torn by a lost sync: below a random row, the previous frame's rows shifted
    sideways by up to a tenth of the width, with snow (uniform noise) in the gap."""
    h, w = frame.shape[:2]
    out = frame.copy()
    row = int(rng.integers(h // 4, h - h // 8))
    shift = int(rng.integers(-w // 10, w // 10 + 1))
    out[row:] = np.roll(previous[row:], shift, axis=1)
    band = slice(row, min(h, row + 6))
    out[band] = rng.integers(0, 256, out[band].shape, dtype=np.uint8)
    return out


def _hblur(channel: NDArray[np.uint8], sigma_px: float) -> NDArray[np.uint8]:
    k = 2 * math.ceil(3.0 * sigma_px) + 1
    return _u8(cv2.GaussianBlur(channel, (k, 1), sigma_px, sigmaY=0.0))

"""Settings of the marker tracker and the camera: the rig file's ``devices.bending`` section.

A rig file with a real camera reads::

    devices:
      bending:
        driver: camera
        camera: {source: 0, width: 640, height: 480, fps: 30, max_age_s: 0.2}
        vision:                       # optional; the defaults match the renderer's stickers
          fingers:
            F1: {colors: [red, yellow, red]}     # base, middle, tip
            F2: {colors: [blue, green, blue]}
          colors:
            red: {ranges: [{lo: [0, 110, 60], hi: [10, 255, 255]},
                           {lo: [165, 110, 60], hi: [179, 255, 255]}]}

HSV values are OpenCV's 8-bit convention: hue 0..179 (degrees / 2), saturation and value 0..255.
A hue range never wraps; red, which straddles hue 0, takes two ranges.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from typing import Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.names import FingerName

Hsv = tuple[int, int, int]
_HSV_MAX = (179, 255, 255)
M = TypeVar("M", bound=BaseModel)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class HsvRange(_Model):
    """An inclusive HSV box in OpenCV's 8-bit convention (H 0..179, S and V 0..255)."""

    lo: Hsv = Field(description="Lower corner [h, s, v] (hue in deg/2, saturation, value; 8 bit)")
    hi: Hsv = Field(description="Upper corner [h, s, v] (hue in deg/2, saturation, value; 8 bit)")

    @model_validator(mode="after")
    def _ordered(self) -> HsvRange:
        """Each channel within its 8-bit range and lo <= hi (use two ranges for a hue wrap)."""
        for i, (lo, hi, top) in enumerate(zip(self.lo, self.hi, _HSV_MAX)):
            ch = "hsv"[i]
            if not (0 <= lo <= top and 0 <= hi <= top):
                raise ValueError(f"{ch} must lie in 0..{top}, got lo {lo}, hi {hi}")
            if lo > hi:
                wrap = " (a hue range that wraps past 179 takes two ranges)" if i == 0 else ""
                raise ValueError(f"{ch}: lo {lo} > hi {hi}{wrap}")
        return self


class MarkerColor(_Model):
    """One sticker color: the union of its HSV ranges (the dict key in ``colors`` names it)."""

    ranges: tuple[HsvRange, ...] = Field(
        min_length=1, max_length=4, description="HSV boxes whose union is this color (8 bit HSV)"
    )


class FingerMarkers(_Model):
    """A finger's three stickers: their colors from base to tip, and where to look for them."""

    colors: tuple[str, str, str] = Field(
        description="Color names of the base, middle and tip markers (two colors per finger, "
        "e.g. [red, yellow, red]); the finger needs exactly this many blobs of each color"
    )
    roi_px: tuple[int, int, int, int] | None = Field(
        None,
        description="Search window [u0, v0, u1, v1] (px, u1 and v1 exclusive); needed "
        "only when both fingers share a color. None: the whole frame",
    )

    def counts(self) -> dict[str, int]:
        """How many markers of each color this finger needs."""
        return dict(Counter(self.colors))


def _default_colors() -> dict[str, MarkerColor]:
    def color(*boxes: tuple[Hsv, Hsv]) -> MarkerColor:
        return MarkerColor(ranges=tuple(HsvRange(lo=lo, hi=hi) for lo, hi in boxes))

    return {
        "red": color(((0, 110, 60), (10, 255, 255)), ((165, 110, 60), (179, 255, 255))),
        "yellow": color(((18, 110, 60), (35, 255, 255))),
        "green": color(((45, 90, 50), (85, 255, 255))),
        "blue": color(((100, 110, 50), (130, 255, 255))),
    }


def _default_fingers() -> dict[FingerName, FingerMarkers]:
    return {
        "F1": FingerMarkers(colors=("red", "yellow", "red")),
        "F2": FingerMarkers(colors=("blue", "green", "blue")),
    }


class VisionSettings(_Model):
    """Marker detection and per-finger marker patterns (defaults: the renderer's stickers)."""

    fingers: dict[FingerName, FingerMarkers] = Field(
        default_factory=_default_fingers, description="Marker pattern of each finger"
    )
    colors: dict[str, MarkerColor] = Field(
        default_factory=_default_colors, description="Sticker colors by name (8 bit HSV ranges)"
    )
    min_area_px: float = Field(
        60.0,
        gt=0,
        description="Smallest marker blob area (px^2)",
        json_schema_extra={"unit": "px^2"},
    )
    max_area_px: float = Field(
        3000.0,
        gt=0,
        description="Largest marker blob area (px^2)",
        json_schema_extra={"unit": "px^2"},
    )
    min_circularity: float = Field(
        0.7,
        ge=0,
        le=1,
        description="Smallest 4 pi area / perimeter^2 of a marker blob (1); "
        "two touching stickers of one color merge into a blob well below it",
    )
    open_px: int = Field(
        3,
        ge=0,
        le=15,
        description="Opening kernel size, removes speckle (px; 0 or 1: off)",
        json_schema_extra={"unit": "px"},
    )
    close_px: int = Field(
        3,
        ge=0,
        le=15,
        description="Closing kernel size, fills pinholes (px; 0 or 1: off)",
        json_schema_extra={"unit": "px"},
    )

    @model_validator(mode="after")
    def _consistent(self) -> VisionSettings:
        """Every finger names defined colors; fingers sharing a color have search windows."""
        if self.min_area_px >= self.max_area_px:
            raise ValueError(
                f"min_area_px {self.min_area_px} must be < max_area_px {self.max_area_px}"
            )
        for name, f in self.fingers.items():
            unknown = sorted(set(f.colors) - set(self.colors))
            if unknown:
                raise ValueError(
                    f"fingers.{name}: unknown color(s) {unknown}; defined: {sorted(self.colors)}"
                )
        self._check_shared()
        return self

    def _check_shared(self) -> None:
        """Fingers that share a color must each have a roi_px, or their markers are ambiguous."""
        names = list(self.fingers)
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                shared = set(self.fingers[a].colors) & set(self.fingers[b].colors)
                if shared and (self.fingers[a].roi_px is None or self.fingers[b].roi_px is None):
                    raise ValueError(
                        f"fingers {a} and {b} share color(s) {sorted(shared)}: "
                        "give both a roi_px, or use distinct colors"
                    )


class CameraSettings(_Model):
    """The camera: which source, at what resolution and rate, and when a frame is too old."""

    source: int | str = Field(
        description="Device index (0), device path (/dev/video0), video file (run.avi) or "
        "image-sequence pattern (frames/frame_%04d.png)"
    )
    width: int = Field(
        640,
        gt=0,
        le=8192,
        description="Requested frame width (px)",
        json_schema_extra={"unit": "px"},
    )
    height: int = Field(
        480,
        gt=0,
        le=8192,
        description="Requested frame height (px)",
        json_schema_extra={"unit": "px"},
    )
    fps: float = Field(
        30.0,
        gt=0,
        le=1000,
        description="Requested frame rate; also the playback rate of a file source (1/s)",
        json_schema_extra={"unit": "1/s"},
    )
    max_age_s: float = Field(
        0.2,
        gt=0,
        le=60,
        description="A frame older than this is stale: its bending is missing (s)",
        json_schema_extra={"unit": "s"},
    )
    realtime: bool = Field(
        True,
        description="Play a file source at fps (true) or as fast as "
        "it decodes (false); ignored for devices",
    )
    fourcc: str | None = Field(
        None,
        min_length=4,
        max_length=4,
        description="Pixel format to request from a device, e.g. MJPG; None: the driver's default",
    )


class CameraBendingSpec(_Model):
    """The rig file entry ``devices.bending`` for ``driver: camera``."""

    driver: Literal["camera"] = Field(description="This driver's name")
    camera: CameraSettings = Field(description="The camera source and timing")
    vision: VisionSettings = Field(
        default_factory=lambda: VisionSettings(), description="Marker detection and finger patterns"
    )


class SimCameraBendingSpec(_Model):
    """The rig file entry ``devices.bending`` for ``driver: sim_camera`` (rendered frames)."""

    driver: Literal["sim_camera"] = Field(description="This driver's name")
    vision: VisionSettings = Field(
        default_factory=lambda: VisionSettings(), description="Marker detection and finger patterns"
    )
    noise_sigma: float = Field(3.0, ge=0, le=100, description="Sensor noise std (8-bit DN)")
    blur_sigma_px: float = Field(
        1.0, ge=0, le=20, description="Optical blur std (px)", json_schema_extra={"unit": "px"}
    )


def validation_message(where: str, exc: ValidationError) -> str:
    """One line per pydantic error, each prefixed with its location under ``where``."""
    return "\n".join(
        f"{'.'.join(str(p) for p in (where, *e['loc']))}: {e['msg']}" for e in exc.errors()
    )


def parse_spec(model: type[M], spec: Mapping[str, Any], where: str) -> M:
    """Validate a rig file device entry; every problem goes into one ConfigError, located."""
    try:
        return model.model_validate(dict(spec))
    except ValidationError as exc:
        raise ConfigError(validation_message(where, exc)) from exc

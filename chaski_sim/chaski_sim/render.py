"""Pictures of the workcell: camera snapshots (PyBullet's tiny software renderer) with labels, and GIFs.

The camera looks at the shared workspace from in front of the arms and above, so both arms, the
four shared locations, the private areas and both bins are in view; labels are drawn onto the
image at the projected positions of the places they name.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from .world import World, pb

__all__ = ["Camera", "snapshot", "save_gif"]


class Camera:
    """A fixed view of the workcell and the projection that goes with it.

    The default looks at the arms from the front (from +x), so the left arm (+y) is on the right
    of the picture; the labels say which is which."""

    def __init__(
        self,
        width: int = 640,
        height: int = 480,
        target: tuple[float, float, float] = (0.15, 0.0, 0.25),
        distance: float = 1.9,
        yaw: float = 90.0,
        pitch: float = -32.0,
        fov: float = 50.0,
    ) -> None:
        self.width, self.height = width, height
        self.view = pb.computeViewMatrixFromYawPitchRoll(list(target), distance, yaw, pitch, 0.0, 2)
        self.proj = pb.computeProjectionMatrixFOV(fov, width / height, 0.05, 10.0)
        # Column-major 4x4 matrices from PyBullet; kept as numpy for projecting label anchors.
        self._vp = np.array(self.proj).reshape(4, 4).T @ np.array(self.view).reshape(4, 4).T

    def project(self, point: Sequence[float]) -> tuple[float, float] | None:
        """Pixel coordinates of a world point (None if behind the camera)."""
        clip = self._vp @ np.array([*point, 1.0])
        if clip[3] <= 1e-9:
            return None
        ndc = clip[:3] / clip[3]
        return (float((ndc[0] + 1) * 0.5 * self.width), float((1 - ndc[1]) * 0.5 * self.height))

    def render(self, world: World) -> Image.Image:
        _, _, rgba, _, _ = world.p.getCameraImage(
            self.width,
            self.height,
            viewMatrix=self.view,
            projectionMatrix=self.proj,
            renderer=pb.ER_TINY_RENDERER,
            lightDirection=[0.6, 0.4, 1.0],
            shadow=1,
        )
        pixels = np.reshape(np.asarray(rgba, dtype=np.uint8), (self.height, self.width, 4))[:, :, :3]
        return Image.fromarray(pixels, "RGB")


def _font(size: int) -> Any:
    try:
        return ImageFont.truetype("DejaVuSans.ttf", size)
    except OSError:
        return ImageFont.load_default()


def _label(draw: ImageDraw.ImageDraw, xy: tuple[float, float] | None, text: str, font: Any, fill: str = "black") -> None:
    if xy is None:
        return
    x, y = xy
    box = draw.textbbox((x, y), text, font=font, anchor="mm")
    draw.rectangle((box[0] - 2, box[1] - 1, box[2] + 2, box[3] + 1), fill=(255, 255, 255))
    draw.text((x, y), text, font=font, fill=fill, anchor="mm")


def snapshot(world: World, camera: Camera | None = None, caption: str | None = None, labels: bool = True) -> Image.Image:
    """One labelled frame of the world as it is now."""
    cam = camera or Camera()
    img = cam.render(world)
    draw = ImageDraw.Draw(img)
    small = _font(max(10, cam.height // 40))
    if labels:
        lay = world.layout
        for k, (x, y) in lay.locations.items():
            _label(draw, cam.project((x + 0.07, y, 0.0)), f"loc{k}", small)
        for name, a in lay.arms.items():
            _label(draw, cam.project((a.bin[0], a.bin[1] + 0.2 * a.side, 0.0)), f"{name} bin", small)
            _label(draw, cam.project((a.base[0] + 0.05, a.base[1] + 0.2 * a.side, 0.02)), f"{name} arm", small, fill="navy")
            _label(draw, cam.project((a.striped[0] + 0.09, a.striped[1], 0.0)), f"{name} private", small)
    if caption:
        big = _font(max(12, cam.height // 30))
        draw.rectangle((0, 0, cam.width, big.size + 10 if hasattr(big, "size") else 24), fill=(255, 255, 255))
        draw.text((8, 4), caption, font=big, fill="black")
    return img


def save_gif(frames: Sequence[Image.Image], path: str | Path, frame_ms: int = 100) -> Path:
    """Write frames as a looping GIF (palette per frame, last frame held a second)."""
    if not frames:
        raise ValueError("no frames to write")
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    pal = [f.convert("P", palette=Image.Palette.ADAPTIVE, colors=128) for f in frames]
    durations = [frame_ms] * (len(pal) - 1) + [1000]
    pal[0].save(out, save_all=True, append_images=pal[1:], duration=durations, loop=0, optimize=False)
    return out

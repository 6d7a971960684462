"""An animation of Experiment 1: the arm, the hand, the true contact and the estimate (GIF)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from phri import PhriError
from phri._files import atomic_file

from .style import TRUE_STYLE, color, setup_title

if TYPE_CHECKING:  # pragma: no cover
    from phri.experiments import Experiment1Result

__all__ = ["animate_experiment_1"]


def animate_experiment_1(
    result: Experiment1Result,
    path: str | os.PathLike,
    *,
    residual: str = "error",
    frame_step: float = 0.04,
    fps: int = 25,
    force_scale: float = 0.01,
) -> Path:
    """A GIF of Experiment 1: the arm, the hand, the true contact point and force (black,
    dashed) and the adaptive estimate from `residual` (point and force arrow, coloured), one
    frame every `frame_step` s of simulated time; arrows `force_scale` m per N."""
    from matplotlib.patches import Circle

    from phri import sim

    log, w = result.log, result.windows
    arm = sim.Scenario.from_dict(log.meta["scenario"]).robot.build()
    dt = float(log.meta["dt"])
    t = result.time
    start = max(0, w.onset - round(0.3 / dt))
    stop = min(len(t) - 1, w.contact_end + round(0.3 / dt))
    frames = list(range(start, stop, max(1, round(frame_step / dt))))
    track = result.estimates[residual]["adaptive"]
    radius = float(log.meta["scenario"]["hand"]["radius"])
    fig = Figure(figsize=(5.6, 5.0), dpi=72)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.12, 0.1, 0.85, 0.82))
    ax.set_aspect("equal")
    ax.set_xlim(-0.1, 1.0)
    ax.set_ylim(-0.35, 0.65)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    c = color(residual)
    anim = {"animated": True}
    (arm_line,) = ax.plot(
        [], [], "-o", color="0.3", lw=6, ms=8, solid_capstyle="round", label="arm", **anim
    )
    hand = Circle((0.0, 0.0), radius, color="#e7a98b", label="hand", **anim)
    ax.add_patch(hand)
    (true_pt,) = ax.plot([], [], "kx", ms=10, mew=2, label="true point", **anim)
    (true_f,) = ax.plot([], [], **TRUE_STYLE, label="true force", **anim)
    (est_pt,) = ax.plot(
        [], [], "o", color=c, ms=8, label=f"estimate ({result.spec(residual).label})", **anim
    )
    (est_f,) = ax.plot([], [], color=c, lw=2.2, **anim)
    text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9, **anim)
    ax.legend(fontsize=7, loc="lower right")
    ax.set_title(f"Experiment 1 ({setup_title(result.setup.name)}), 1 cm per N", fontsize=10)
    artists = (arm_line, hand, true_pt, true_f, est_pt, est_f, text)
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)

    def arrow(line, p: np.ndarray, f: np.ndarray) -> None:
        line.set_data([p[0] - force_scale * f[0], p[0]], [p[1] - force_scale * f[1], p[1]])

    images: list = []
    for k in frames:
        joints = np.asarray(arm.joint_positions(log.q_true[k]))
        arm_line.set_data(joints[:, 0], joints[:, 1])
        hand.center = tuple(log.hand_position[k])
        if log.contact_link[k] >= 0:
            p = log.contact_point[k]
            true_pt.set_data([p[0]], [p[1]])
            arrow(true_f, p, log.contact_force[k])
        else:
            true_pt.set_data([], [])
            true_f.set_data([], [])
        if np.isfinite(track.distance[k]):
            p = track.point[k]
            est_pt.set_data([p[0]], [p[1]])
            arrow(est_f, p, track.force[k])
        else:
            est_pt.set_data([], [])
            est_f.set_data([], [])
        text.set_text(
            f"t = {t[k]:.2f} s   |F| = {float(np.hypot(*log.contact_force[k])):5.1f} N (sensor)   "
            f"|F̂| = {float(np.hypot(*track.force[k])):5.1f} N"
        )
        canvas.restore_region(background)
        for a in artists:
            ax.draw_artist(a)
        images.append(np.array(canvas.buffer_rgba())[:, :, :3])
    images = _paletted(images)
    p_out = Path(path)
    try:
        with atomic_file(p_out) as tmp:
            images[0].save(
                tmp,
                format="GIF",
                save_all=True,
                append_images=images[1:],
                duration=round(1000 / fps),
                loop=0,
            )
    except OSError as exc:
        raise PhriError(f"{p_out}: cannot write the animation ({exc})") from exc
    return p_out


#: Colours of the GIF's palette, and how many frames (evenly spaced) it is chosen from.
PALETTE_COLORS = 64
PALETTE_FRAMES = 4


def _paletted(frames: list[np.ndarray]) -> list:
    """The (H, W, 3) uint8 `frames` as paletted images sharing one palette: `PALETTE_COLORS`
    colours chosen by median cut from `PALETTE_FRAMES` evenly spaced frames (the background, the
    legend and the artists' colours are in every frame), each pixel mapped to its nearest
    palette colour (each distinct colour of a frame looked up once). As close to the frames as
    a median cut of every frame, at a fraction of its time."""
    from PIL import Image  # a dependency of matplotlib

    picks = np.linspace(0, len(frames) - 1, min(PALETTE_FRAMES, len(frames))).round()
    sample = np.concatenate([frames[int(i)] for i in picks], axis=0)
    chosen = Image.fromarray(sample).quantize(
        colors=PALETTE_COLORS, method=Image.Quantize.MEDIANCUT
    )
    palette = chosen.getpalette() or []
    rgb = np.asarray(palette, dtype=np.int64).reshape(-1, 3)
    out = []
    for frame in frames:
        a = frame.astype(np.int64)
        packed = (a[..., 0] << 16) | (a[..., 1] << 8) | a[..., 2]
        colours, index = np.unique(packed.ravel(), return_inverse=True)
        c = np.stack([colours >> 16, (colours >> 8) & 255, colours & 255], axis=1)
        nearest = np.argmin(((c[:, None, :] - rgb[None, :, :]) ** 2).sum(axis=2), axis=1)
        image = Image.fromarray(nearest.astype(np.uint8)[index].reshape(a.shape[:2]), mode="P")
        image.putpalette(palette)
        out.append(image)
    return out

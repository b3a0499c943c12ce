"""Pictures of a validation: a render at each cut, joint plots against the limits, an animation.

Renders use the validation world (PyBullet TinyRenderer, headless) through cameras placed to see
the shear; plots use matplotlib's Agg backend; the animation is a GIF written with Pillow, or a
PNG strip of a few frames where Pillow is missing.
"""

from __future__ import annotations

import importlib.util
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from prunebot.camera import CameraModel
from prunebot.formats.output_paths import file_name_part
from prunebot.formats.plan_folder import LoadedPlan
from prunebot.progress import ProgressCallback, no_progress
from prunebot.sim.render import render
from prunebot.validation.replay import ReplayWorld

if TYPE_CHECKING:
    from prunebot.validation.validator import Validator
from prunebot.validation.report import ValidationReport

logger = logging.getLogger(__name__)

PASS_RGB = (40, 170, 60)
FAIL_RGB = (210, 40, 40)


def look_at(eye_base: np.ndarray, target_base: np.ndarray) -> np.ndarray:
    """T_base_camera of an OpenCV camera (z forward, y down) at `eye_base` looking at the target."""
    z = target_base - eye_base
    z = z / np.linalg.norm(z)
    up = np.array([0.0, 0.0, 1.0])
    if abs(float(z @ up)) > 0.99:
        up = np.array([1.0, 0.0, 0.0])
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack((x, y, z))
    T[:3, 3] = eye_base
    return T


def _render(world: ReplayWorld, camera: CameraModel) -> np.ndarray:
    rgb: np.ndarray = render(world.world, camera).rgb
    return rgb


def _camera(*, width: int, height: int, T_base_camera: np.ndarray) -> CameraModel:
    return CameraModel.from_fov(
        width=width,
        height=height,
        hfov_deg=60.0,
        vfov_deg=60.0 * height / width,
        T_base_camera=T_base_camera,
        name="validation",
    )


def _label(rgb: np.ndarray, text: str, *, colour: tuple[int, int, int]) -> np.ndarray:
    from PIL import Image, ImageDraw

    image = Image.fromarray(rgb)
    draw = ImageDraw.Draw(image)
    draw.rectangle((0, 0, image.width, 16), fill=(0, 0, 0))
    draw.text((4, 2), text, fill=colour)
    return np.asarray(image)


def _save_png(rgb: np.ndarray, path: Path) -> None:
    from PIL import Image

    Image.fromarray(rgb).save(path)


def render_cuts(
    world: ReplayWorld,
    plan: LoadedPlan,
    report: ValidationReport,
    out_dir: Path,
    *,
    width: int = 480,
    height: int = 360,
) -> dict[str, Path]:
    """One PNG per cut, by cut id: the robot at the shear-close sample, seen from beside the shear.

    The file is `cut_<id>.png`, the id made safe for a file name (`file_name_part`; a second cut
    whose id becomes the same name gets `_2`, ...).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    results = {c.cut_id: c for c in report.cuts}
    written: dict[str, Path] = {}
    for cut in plan.cuts:
        world.set_configuration(plan.q[plan.sample_at(cut.t_shear_close)])
        T = world.tcp_pose()
        eye = T[:3, 3] + 0.35 * T[:3, 0] - 0.15 * T[:3, 2] + np.array([0.0, 0.0, 0.10])
        camera = _camera(width=width, height=height, T_base_camera=look_at(eye, T[:3, 3]))
        rgb = _render(world, camera)
        result = results.get(cut.id)
        passed = result is not None and result.passed
        text = f"cut {cut.id} (cane {cut.cane_id}) t={cut.t_shear_close:.2f}s " + (
            "PASS" if passed else "FAIL"
        )
        path = _unused(out_dir, f"cut_{file_name_part(cut.id)}", set(written.values()))
        _save_png(_label(rgb, text, colour=PASS_RGB if passed else FAIL_RGB), path)
        written[cut.id] = path
    return written


def _unused(out_dir: Path, stem: str, taken: set[Path]) -> Path:
    """`out_dir / stem.png`, or with `_2`, `_3`, ... when another cut already took it."""
    path, count = out_dir / f"{stem}.png", 1
    while path in taken:
        count += 1
        path = out_dir / f"{stem}_{count}.png"
    return path


def plot_joints(
    plan: LoadedPlan,
    lower: np.ndarray,
    upper: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    path: Path,
) -> Path:
    """q, qd, qdd of every joint against its limits (dashed), cut segments shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(3, 1, figsize=(11, 9), sharex=True)
    rows = (
        (plan.q, "q [rad]", lower, upper),
        (plan.qd, "qd [rad/s]", -velocity, velocity),
        (plan.qdd, "qdd [rad/s^2]", -acceleration, acceleration),
    )
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for axis, (values, label, low, high) in zip(axes, rows, strict=True):
        for j, name in enumerate(plan.joint_names):
            colour = colours[j % len(colours)]
            axis.plot(plan.t, values[:, j], color=colour, linewidth=1.0, label=name)
            for bound in (low[j], high[j]):
                axis.axhline(bound, color=colour, linestyle="--", linewidth=0.6, alpha=0.6)
        span = 1.1 * max(float(np.max(np.abs(values))), float(np.max(np.abs([low, high]))), 1e-3)
        axis.set_ylim(-span, span)
        axis.set_ylabel(label)
        for segment in plan.segments:
            if segment.kind == "cut":
                axis.axvspan(segment.t_start, segment.t_end, color="red", alpha=0.12)
        axis.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("t [s] (shaded: shear closed; dashed: limits)")
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def animation_frames(
    world: ReplayWorld,
    plan: LoadedPlan,
    *,
    fps: float,
    max_frames: int,
    width: int,
    height: int,
    progress: Callable[[int, int], None] | None = None,
) -> list[np.ndarray]:
    """Renders of the whole motion at `fps` (at most `max_frames`), from one 3/4 view."""
    world.set_configuration(plan.q[0])
    tcp = []
    for cut in plan.cuts:
        world.set_configuration(plan.q[plan.sample_at(cut.t_shear_close)])
        tcp.append(world.tcp_pose()[:3, 3])
    target = np.mean(tcp, axis=0) if tcp else np.array([0.6, 0.0, 0.3])
    eye = np.array([-0.3, -1.2, 0.9])
    camera = _camera(width=width, height=height, T_base_camera=look_at(eye, target * 0.7))
    count = int(min(max_frames, max(2, plan.duration * fps + 1)))
    times = np.linspace(0.0, plan.duration, count)
    frames = []
    for k, t in enumerate(times):
        world.set_configuration(plan.q[plan.sample_at(float(t))])
        frames.append(_label(_render(world, camera), f"t={t:.1f}s", colour=(255, 255, 255)))
        if progress is not None:
            progress(k + 1, count)
    return frames


def write_animation(frames: list[np.ndarray], path_stem: Path, *, fps: float) -> Path:
    """A GIF (Pillow) or, without Pillow, a PNG strip of up to 8 of the frames; returns the file."""
    if importlib.util.find_spec("PIL") is not None:
        from PIL import Image

        images = [Image.fromarray(f).convert("P", palette=Image.Palette.ADAPTIVE) for f in frames]
        path = path_stem.with_suffix(".gif")
        images[0].save(
            path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0
        )
        return path
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picks = np.linspace(0, len(frames) - 1, min(8, len(frames))).astype(int)
    strip = np.concatenate([frames[i] for i in picks], axis=1)
    path = path_stem.with_suffix(".png")
    plt.imsave(path, strip)
    return path


def write_media(
    validator: Validator,
    report: ValidationReport,
    out: Path,
    *,
    fps: float = 4.0,
    max_frames: int = 120,
    progress: ProgressCallback = no_progress,
) -> ValidationReport:
    """Write cuts/cut_<id>.png, joints.png and the animation into `out`; the report lists them."""
    plan, limits = validator.inputs.plan, validator.inputs.robot.limits
    started = time.perf_counter()
    files: dict[str, str] = {}
    for cut_id, path in render_cuts(validator.world, plan, report, out / "cuts").items():
        files[f"cut_{cut_id}"] = str(path)
    joints = plot_joints(
        plan, limits.lower, limits.upper, limits.velocity, limits.acceleration, out / "joints.png"
    )
    files["joints"] = str(joints)
    frames = animation_frames(
        validator.world,
        plan,
        fps=fps,
        max_frames=max_frames,
        width=320,
        height=240,
        progress=lambda d, n: progress("animation", d, n),
    )
    files["animation"] = str(write_animation(frames, out / "execution", fps=fps))
    timings = dict(report.timings_s, media=time.perf_counter() - started)
    return report.model_copy(update={"media": files, "timings_s": timings})

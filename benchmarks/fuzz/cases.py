"""The valid seed inputs, the commands that read them and the hostile cases made from them.

`build_seeds` writes one valid input of every kind once (a simulated scene and its plan, cut
targets and a capsule vine, the shipped settings, a robot description, 3D2cut annotations, a
measured CSV, a joint state). A `Target` is one command reading one of them; `make_case` copies
the target's inputs into a case folder and mutates the one the case is about (its bytes, its
document, its arrays, a numeric option, or the output path), deterministically from the seed.
"""

from __future__ import annotations

import hashlib
import json
import os
import random
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from benchmarks.fuzz import mutations as m

REPO = Path(__file__).resolve().parents[2]
ANNOTATION = "Set00_IMG_3284_annotation.json"

Argv = Callable[[Path, Path], list[str]]
"""(input folder, output path) -> the arguments after `prunebot`."""


@dataclass(frozen=True)
class Target:
    """One command reading one input file.

    Attributes:
        name: short label (`plan --targets`).
        command: the prunebot command, for the counts per command.
        inputs: seed entries (files or folders, relative to the seed folder) copied into `in/`.
        mutated: the file mutated, relative to `in/`.
        fmt: how it is mutated: json, yaml, npy, npz, png, csv.
        argv: the command line (see `Argv`).
        out: the output path's name under the case's `out/` ("" when the command writes none).
        out_file: a file the command writes inside an output folder ("" for a file output).
        args: numeric options and their valid values, mutated by the `args` kind.
        verdicts: exit statuses that are a legitimate verdict besides 0 (validate's 1: fail).

    """

    name: str
    command: str
    inputs: tuple[str, ...]
    mutated: str
    fmt: str
    argv: Argv
    out: str = ""
    out_file: str = ""
    args: dict[str, str] = field(default_factory=dict)
    verdicts: tuple[int, ...] = ()


OUT_KINDS = ("out_is_input", "out_is_input_folder", "out_is_directory", "out_under_file")
OUT_KINDS_LINK = ("out_hard_link",)
NPZ_ARRAYS = ("t", "q", "qd", "qdd")


def kinds_of(target: Target) -> list[str]:
    """Every mutation kind that applies to `target`."""
    by_format = {
        "json": [*m.TEXT_KINDS, *m.TREE_KINDS],
        "yaml": [*m.TEXT_KINDS, "alias_bomb", *m.TREE_KINDS],
        "npy": [*m.ARRAY_KINDS, "truncate", "binary", "empty", "text"],
        "npz": [f"{a}:{k}" for a in NPZ_ARRAYS for k in m.ARRAY_KINDS] + ["truncate", "binary"],
        "png": list(m.IMAGE_KINDS),
        "csv": [*m.CSV_KINDS, "utf16", "binary", "truncate"],
    }
    kinds = list(by_format[target.fmt])
    kinds += [f"args:{name}" for name in target.args]
    if target.out:
        kinds += [*OUT_KINDS, *OUT_KINDS_LINK]
    return kinds


def _perceive(extra: list[str]) -> Argv:
    def argv(inp: Path, out: Path) -> list[str]:
        return ["perceive", "--coco", str(inp / "instances.json"), "--out", str(out), *extra]

    return argv


def _plan_targets(extra: list[str], vine: str = "vine.json") -> Argv:
    def argv(inp: Path, out: Path) -> list[str]:
        files = ["--targets", str(inp / "targets.json"), "--vine", str(inp / vine)]
        return ["plan", *files, "--robot", "ur5", "--out", str(out), *_in(inp, extra)]

    return argv


def _plan_scene(extra: list[str]) -> Argv:
    return lambda inp, out: [
        "plan", "--scene", str(inp / "scene"), "--out", str(out), *_in(inp, extra)
    ]  # fmt: skip


def _plan_capture(inp: Path, out: Path) -> list[str]:
    files = {"rgb": "rgb.png", "depth": "depth.npy", "camera": "camera.yaml"}
    argv = ["plan", *[x for k, v in files.items() for x in (f"--{k}", str(inp / v))]]
    return [
        *argv,
        "--segmentation",
        str(inp / "instances.json"),
        "--robot",
        "ur5",
        "--out",
        str(out),
    ]


def _validate(extra: list[str]) -> Argv:
    def argv(inp: Path, out: Path) -> list[str]:
        folders = [str(inp / "plan"), "--scene", str(inp / "scene")]
        return ["validate", *folders, "--out", str(out), "--no-media", *_in(inp, extra)]

    return argv


def _in(inp: Path, extra: list[str]) -> list[str]:
    """`extra` with `@name` replaced by the input path `inp/name`."""
    return [str(inp / a[1:]) if a.startswith("@") else a for a in extra]


def _targets() -> list[Target]:
    scene = ("scene",)
    coco = ("scene/instances.json",)
    capture = tuple(f"scene/{n}" for n in ("rgb.png", "depth.npy", "camera.yaml", "instances.json"))
    vine = ("targets.json", "vine.json")
    pv = ("plan", "scene")
    robot = ("robot",)
    return [
        Target("perceive --coco", "perceive", coco, "instances.json", "json", _perceive([]),
               out="points.json"),
        Target("perceive --image", "perceive", (*coco, "scene/rgb.png"), "rgb.png", "png",
               lambda i, o: [*_perceive(["--image", str(i / "rgb.png")])(i, o),
                             "--overlay", str(o.parent / "overlay.png")], out="points.json"),
        Target("perceive --config", "perceive", (*coco, "config/perception.yaml"),
               "perception.yaml", "yaml",
               lambda i, o: _perceive(["--config", str(i / "perception.yaml")])(i, o),
               out="points.json"),
        Target("plan --targets", "plan", vine, "targets.json", "json", _plan_targets([]),
               out="plan", out_file="plan.json"),
        Target("plan --vine json", "plan", vine, "vine.json", "json", _plan_targets([]),
               out="plan", out_file="plan.json"),
        Target("plan --vine yaml", "plan", ("targets.json", "vine.yaml"), "vine.yaml", "yaml",
               _plan_targets([], vine="vine.yaml"), out="plan", out_file="plan.json"),
        Target("plan --config", "plan", (*vine, "config/planning.yaml"), "planning.yaml", "yaml",
               _plan_targets(["--config", "@planning.yaml"]), out="plan", out_file="plan.json"),
        Target("plan --scene scene.json", "plan", scene, "scene/scene.json", "json",
               _plan_scene([]), out="plan", out_file="plan.json"),
        Target("plan --scene camera.yaml", "plan", scene, "scene/camera.yaml", "yaml",
               _plan_scene([]), out="plan", out_file="plan.json"),
        Target("plan --scene instances.json", "plan", scene, "scene/instances.json", "json",
               _plan_scene([])),
        Target("plan --row", "plan", (*scene, "config/row.yaml"), "row.yaml", "yaml",
               _plan_scene(["--row", "@row.yaml"])),
        Target("plan --depth", "plan", capture, "depth.npy", "npy", _plan_capture,
               out="plan", out_file="plan.json"),
        Target("plan --camera", "plan", capture, "camera.yaml", "yaml", _plan_capture),
        Target("plan --rgb", "plan", capture, "rgb.png", "png", _plan_capture),
        Target("validate plan.json", "validate", pv, "plan/plan.json", "json", _validate([]),
               out="validation", out_file="report.json", args={"--fps": "4"}, verdicts=(1,)),
        Target("validate trajectory.npz", "validate", pv, "plan/trajectory.npz", "npz",
               _validate([]), verdicts=(1,)),
        Target("validate scene.json", "validate", pv, "scene/scene.json", "json", _validate([]),
               verdicts=(1,)),
        Target("validate ground_truth.json", "validate", pv, "scene/ground_truth.json", "json",
               _validate([]), verdicts=(1,)),
        Target("validate --config", "validate", (*pv, "config/validation.yaml"),
               "validation.yaml", "yaml", _validate(["--config", "@validation.yaml"]),
               verdicts=(1,)),
        Target("eval-3d2cut", "eval-3d2cut", ("3d2cut",), f"3d2cut/{ANNOTATION}", "json",
               lambda i, o: ["eval-3d2cut", str(i / "3d2cut"), "--out", str(o),
                             "--scale", "0.25"], out="report.json", args={"--scale": "0.25"}),
        Target("ik --robot", "ik", robot, "robot/ur5_shear.yaml", "yaml",
               lambda i, o: ["ik", "--position", "0.5", "0.1", "0.4",
                             "--robot", str(i / "robot/ur5_shear.yaml"), "--json", str(o)],
               out="ik.json", args={"--position": "0.5"}, verdicts=(1,)),
        Target("ik --config", "ik", ("config/ik.yaml",), "ik.yaml", "yaml",
               lambda i, o: ["ik", "--position", "0.5", "0.1", "0.4", "--config",
                             str(i / "ik.yaml"), "--json", str(o)], out="ik.json",
               verdicts=(1,)),
        Target("robot", "robot", robot, "robot/ur5_shear.yaml", "yaml",
               lambda i, o: ["robot", "--robot", str(i / "robot/ur5_shear.yaml")]),
        Target("sim generate --config", "sim generate", ("config/sim.yaml",), "sim.yaml", "yaml",
               lambda i, o: ["sim", "generate", "--seed", "0", "--out", str(o), "--config",
                             str(i / "sim.yaml")], out="scene", out_file="scene.json"),
        Target("roll-tune --fit", "roll-tune", ("measured.csv",), "measured.csv", "csv",
               lambda i, o: ["roll-tune", "--fit", str(i / "measured.csv"), "--robot", "ur5",
                             "--out", str(o)], out="roll", out_file="ur5_shear.yaml"),
        Target("check-start", "check-start", ("plan", "joint_state.yaml"), "joint_state.yaml",
               "yaml", lambda i, o: ["check-start", str(i / "plan"), "--joint-state",
                                     str(i / "joint_state.yaml")]),
    ]  # fmt: skip


TARGETS: list[Target] = _targets()


# --- seeds --------------------------------------------------------------------------------------


def prunebot(*args: str) -> list[str]:
    """The command line that runs prunebot with this interpreter."""
    return [sys.executable, "-m", "prunebot.cli", *args]


def build_seeds(folder: Path, targets: list[Target] | None = None) -> Path:
    """Write the valid inputs `targets` (default: all) read into `folder`; kept for later runs.

    Each seed part is written once (a marker file `.PART` says it is complete).
    """
    needed = {entry.split("/")[0] for t in targets or TARGETS for entry in t.inputs}
    folder.mkdir(parents=True, exist_ok=True)
    for makes, needs, _write in reversed(_SEED_PARTS.values()):
        if makes & needed:
            needed |= needs
    for part, (makes, _needs, write) in _SEED_PARTS.items():
        if makes & needed and not (folder / f".{part}").exists():
            write(folder)
            (folder / f".{part}").touch()
    return folder


def _write_scene(folder: Path) -> None:
    shutil.rmtree(folder / "scene", ignore_errors=True)
    _run(prunebot("sim", "generate", "--seed", "0", "--out", str(folder / "scene")))


def _write_plan(folder: Path) -> None:
    shutil.rmtree(folder / "plan", ignore_errors=True)
    _run(prunebot("plan", "--scene", str(folder / "scene"), "--out", str(folder / "plan")))


def _write_config(folder: Path) -> None:
    (folder / "config").mkdir(exist_ok=True)
    for name in ("perception", "planning", "sim", "validation", "ik", "row"):
        shutil.copy(REPO / "config" / f"{name}.yaml", folder / "config")


def _write_robot(folder: Path) -> None:
    shutil.rmtree(folder / "robot", ignore_errors=True)
    shutil.copytree(REPO / "robots" / "tools", folder / "robot" / "tools")
    shutil.copy(REPO / "robots" / "ur5_shear.yaml", folder / "robot")


def _write_measured(folder: Path) -> None:
    (folder / "measured.csv").write_text(
        "# blade angles\ncut_id,commanded_deg,measured_deg\nc0,10.0,12.5\nc1,-30,-27.0\nc2,0,2.5\n"
    )


def _run(argv: list[str]) -> None:
    subprocess.run(argv, check=True, cwd=REPO, capture_output=True)


def _write_vine(folder: Path) -> None:
    from prunebot.formats.targets import save_targets
    from prunebot.sim.capsule_vine import synthetic_vine

    vine = synthetic_vine(n_cuts=2, seed=0)
    save_targets(vine.targets, folder / "targets.json")
    text = json.dumps(vine.description, indent=1)
    (folder / "vine.json").write_text(text)
    (folder / "vine.yaml").write_text(yaml.safe_dump(json.loads(text)))


def _write_3d2cut(folder: Path) -> None:
    """One 3D2cut annotation, when the dataset folder holds it (else eval-3d2cut is left out)."""
    source = Path(os.environ.get("PRUNEBOT_3D2CUT_DIR", REPO.parent / "shared/data/3d2cut"))
    if (source / ANNOTATION).is_file():
        (folder / "3d2cut").mkdir(exist_ok=True)
        shutil.copy(source / ANNOTATION, folder / "3d2cut")


def available_targets(seeds: Path) -> list[Target]:
    """The targets whose seed inputs exist in `seeds`."""
    return [t for t in TARGETS if all((seeds / entry).exists() for entry in t.inputs)]


def _write_joint_state(folder: Path) -> None:
    """The plan's first configuration as `ros2 topic echo --once /joint_states` prints it."""
    with np.load(folder / "plan" / "trajectory.npz") as data:
        names = [str(n) for n in data["joint_names"]]
        q0 = [float(v) for v in data["q"][0]]
    header = "header:\n  stamp:\n    sec: 1\n    nanosec: 2\n  frame_id: ''\n"
    body = yaml.safe_dump({"name": names, "position": q0, "velocity": [], "effort": []})
    (folder / "joint_state.yaml").write_text(header + body + "---\n")


_SEED_PARTS: dict[str, tuple[set[str], set[str], Callable[[Path], None]]] = {
    # part: (the seed entries it writes, the parts it needs first, its writer); in build order
    "scene": ({"scene"}, set(), _write_scene),
    "plan": ({"plan"}, {"scene"}, _write_plan),
    "vine": ({"targets.json", "vine.json", "vine.yaml"}, set(), _write_vine),
    "config": ({"config"}, set(), _write_config),
    "robot": ({"robot"}, set(), _write_robot),
    "3d2cut": ({"3d2cut"}, set(), _write_3d2cut),
    "measured": ({"measured.csv"}, set(), _write_measured),
    "joint_state": ({"joint_state.yaml"}, {"plan"}, _write_joint_state),
}


# --- cases --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Case:
    """One hostile case, made in `folder` (inputs in `folder/in`)."""

    index: int
    target: Target
    kind: str
    detail: str
    argv: list[str]
    folder: Path
    injected_non_finite: bool


def plan_cases(n: int, seed: int, targets: list[Target]) -> list[tuple[int, Target, str]]:
    """`n` (index, target, kind), round robin over `targets`, cycling through their kinds."""
    orders = {}
    for target in targets:
        kinds = kinds_of(target)
        random.Random(f"{seed}:{target.name}").shuffle(kinds)
        orders[target.name] = kinds
    planned = []
    for index in range(n):
        target = targets[index % len(targets)]
        kinds = orders[target.name]
        planned.append((index, target, kinds[(index // len(targets)) % len(kinds)]))
    return planned


def make_case(index: int, target: Target, kind: str, seeds: Path, folder: Path, seed: int) -> Case:
    """Copy the target's inputs into `folder/in` and apply the mutation `kind`."""
    rng = random.Random(f"{seed}:{index}")
    inp = folder / "in"
    for entry in target.inputs:
        source = seeds / entry
        dest = inp / source.name
        if source.is_dir():
            shutil.copytree(source, dest)
        else:
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(source, dest)
    out = folder / "out" / (target.out or "unused")
    out.parent.mkdir(parents=True, exist_ok=True)
    injected = False
    if kind.startswith("out_"):
        out, detail = _mutate_out(kind, target, inp, out)
    elif kind.startswith("args:"):
        detail = ""
    else:
        detail, injected = _mutate_file(inp / target.mutated, target.fmt, kind, rng)
    argv = target.argv(inp, out)
    if kind.startswith("args:"):
        argv, detail = _mutate_args(argv, kind.split(":", 1)[1], rng)
    return Case(index, target, kind, detail, argv, folder, injected)


def _mutate_file(path: Path, fmt: str, kind: str, rng: random.Random) -> tuple[str, bool]:
    """Mutate `path` in place; (what was done, whether a non-finite number was written)."""
    data = path.read_bytes()
    if fmt in ("json", "yaml") and kind in m.TREE_KINDS:
        document = json.loads(data) if fmt == "json" else next(yaml.safe_load_all(data))
        document, detail = m.mutate_tree(document, kind, rng)
        path.write_bytes(m.dump_json(document) if fmt == "json" else m.dump_yaml(document))
        return detail, _has_non_finite(document)
    if fmt == "png":
        path.write_bytes(m.mutate_image_bytes(data, kind, rng))
        return kind, False
    if fmt == "npy" and kind in m.ARRAY_KINDS:
        array, detail = m.mutate_array(np.load(path), kind, rng)
        path.write_bytes(m.npy_bytes(array))
        return detail, not bool(np.isfinite(array).all()) if array.dtype.kind in "fc" else False
    if fmt == "npz" and ":" in kind:
        return _mutate_npz(path, *kind.split(":"), rng)
    if fmt == "csv" and kind in m.CSV_KINDS:
        text, detail = m.mutate_csv(data.decode(), kind, rng)
        path.write_text(text)
        return detail, kind in ("nan", "inf")
    mutate = m.mutate_image_bytes if fmt in ("npy", "npz") else m.mutate_text_bytes
    path.write_bytes(mutate(data, kind, rng))
    return kind, False


def _mutate_npz(path: Path, name: str, kind: str, rng: random.Random) -> tuple[str, bool]:
    """Mutate one array of trajectory.npz; half the time plan.json's digest is made to match."""
    with np.load(path) as data:
        arrays = {key: data[key] for key in data.files}
    arrays[name], detail = m.mutate_array(arrays[name], kind, rng)
    path.write_bytes(m.npz_bytes(arrays))
    if rng.random() < 0.5:
        plan_json = path.parent / "plan.json"
        plan = json.loads(plan_json.read_text())
        plan.setdefault("sha256", {})[path.name] = hashlib.sha256(path.read_bytes()).hexdigest()
        plan_json.write_text(json.dumps(plan, indent=1))
        detail += ", digest updated"
    value = arrays[name]
    injected = value.dtype.kind in "fc" and not bool(np.isfinite(value).all())
    return f"{name}: {detail}", injected


def _mutate_out(kind: str, target: Target, inp: Path, out: Path) -> tuple[Path, str]:
    """The output path a case gives instead of `out`."""
    mutated = inp / target.mutated
    if kind == "out_is_input":
        return mutated, "output is the input file"
    if kind == "out_is_input_folder":
        return mutated.parent, "output is the input folder"
    if kind == "out_is_directory":
        folder = out / target.out_file if target.out_file else out
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "keep.txt").write_text("kept\n")
        return out, f"{folder.name} is a folder"
    if kind == "out_under_file":
        return mutated / "x" / (target.out or "out"), "output lies under a file"
    link = out / target.out_file if target.out_file else out
    link.parent.mkdir(parents=True, exist_ok=True)
    os.link(mutated, link)
    return out, f"{link.name} is a hard link of the input"


def _mutate_args(argv: list[str], option: str, rng: random.Random) -> tuple[list[str], str]:
    """`argv` with the value after `option` replaced by a hostile number or word."""
    value = rng.choice(["nan", "inf", "-inf", "0", "-1", "1e308", "1e-12", "x"])
    if option not in argv:
        return [*argv, option, value], f"{option} {value}"
    at = argv.index(option) + 1
    return [*argv[:at], value, *argv[at + 1 :]], f"{option} {value}"


def _has_non_finite(document: Any) -> bool:
    """Whether a parsed document holds a NaN or an infinity."""
    return any(
        isinstance(node, float) and not np.isfinite(node)
        for node in (m.get_node(document, path) for path in m.tree_paths(document))
    )

import json

import cv2
import numpy as np

from prunebot.cli import run
from prunebot.perception.coco import segmentation_to_coco_dataset, segmentation_to_coco_results
from tests.perception.builders import (
    CROSSING_CANE,
    NODE,
    OWN_CANE,
    crossing_plant,
    reference_plant,
)


def write(path, data):
    path.write_text(json.dumps(data))
    return path


def test_perceive_end_to_end(tmp_path):
    coco = write(tmp_path / "gt.json", segmentation_to_coco_dataset(reference_plant(), image_id=4))
    out, overlay = tmp_path / "out" / "points.json", tmp_path / "overlay.png"
    assert run(["perceive", "--coco", str(coco), "--out", str(out), "--overlay", str(overlay)]) == 0
    doc = json.loads(out.read_text())
    assert doc["schema"] == "prunebot.perception.points/1"
    assert doc["image"] == {"width": 200, "height": 200, "image_id": 4, "file_name": "image_4.png"}
    assert {(e["parent_id"], e["child_id"]) for e in doc["graph"]["edges"]} >= {(0, 1), (1, 2)}
    (cut,) = [p for p in doc["pruning_points"] if p["selected"]]
    assert (cut["x_px"], cut["y_px"], cut["roll_rad"], cut["cane_id"]) == (52.5, 84.5, 0.0, 1)
    assert [b["item_id"] for b in cut["between"]] == [12, 13]
    image = cv2.imread(str(overlay))
    assert image.shape == (200, 200, 3)
    assert tuple(image[84, 52]) == (0, 0, 255)  # the selected cut, red (BGR)


def test_perceive_with_image_and_id_and_config(tmp_path):
    seg = reference_plant()
    coco = write(tmp_path / "results.json", segmentation_to_coco_results(seg, image_id=9))
    picture = tmp_path / "vine.png"
    cv2.imwrite(str(picture), np.full((200, 200, 3), 80, dtype=np.uint8))
    config = tmp_path / "perception.yaml"
    config.write_text("version: 1\npruning:\n  nodes_to_keep: 1\n")
    out, overlay = tmp_path / "points.json", tmp_path / "o.png"
    args = ["perceive", "--coco", str(coco), "--image-id", "9", "--image", str(picture)]
    args += ["--out", str(out), "--overlay", str(overlay), "--config", str(config)]
    assert run(args) == 0
    doc = json.loads(out.read_text())
    assert doc["settings"]["pruning"]["nodes_to_keep"] == 1
    assert tuple(cv2.imread(str(overlay))[5, 5]) == (80, 80, 80)  # drawn over the image


def test_perceive_refuses_to_overwrite_inputs(tmp_path, capsys):
    coco = write(tmp_path / "gt.json", segmentation_to_coco_dataset(reference_plant()))
    before = coco.read_text()
    assert run(["perceive", "--coco", str(coco), "--out", str(coco)]) == 2
    assert coco.read_text() == before
    assert "same file as --coco" in capsys.readouterr().err
    other = tmp_path / "p.json"
    assert run(["perceive", "--coco", str(coco), "--out", str(other), "--overlay", str(other)]) == 2


def test_perceive_reports_bad_input(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    assert run(["perceive", "--coco", str(bad), "--out", str(tmp_path / "p.json")]) == 2
    assert "not valid JSON" in capsys.readouterr().err
    config = tmp_path / "c.yaml"
    config.write_text("connections:\n  dilatation: 3\n")
    coco = write(tmp_path / "gt.json", segmentation_to_coco_dataset(reference_plant()))
    args = [
        "perceive",
        "--coco",
        str(coco),
        "--out",
        str(tmp_path / "p.json"),
        "--config",
        str(config),
    ]
    assert run(args) == 2
    assert "unknown key 'connections.dilatation'" in capsys.readouterr().err
    assert not (tmp_path / "p.json").exists()


def test_perceive_with_depth_gives_each_node_to_the_cane_at_its_depth(tmp_path, capsys):
    segmentation, depth = crossing_plant()
    coco = write(tmp_path / "gt.json", segmentation_to_coco_dataset(segmentation, image_id=1))
    depth_file = tmp_path / "depth.npy"
    np.save(depth_file, depth)

    def parent(args):
        out = tmp_path / "points.json"
        assert run(["perceive", "--coco", str(coco), "--out", str(out), *args]) == 0
        items = {i["id"]: i for i in json.loads(out.read_text())["graph"]["items"]}
        return items[NODE]["parent_id"]

    assert parent([]) == CROSSING_CANE
    assert parent(["--depth", str(depth_file)]) == OWN_CANE
    small = tmp_path / "small.npy"
    np.save(small, depth[:100])
    out = tmp_path / "x.json"
    assert run(["perceive", "--coco", str(coco), "--out", str(out), "--depth", str(small)]) == 2
    assert "small.npy is 200x100 px but the segmentation is 200x200 px" in capsys.readouterr().err
    assert not out.exists()

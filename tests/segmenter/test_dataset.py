import json
import shutil

import numpy as np
import pytest
import torch

from prunebot.errors import PrunebotError, TrainingDataError, UnknownCategoryError
from prunebot.perception.settings import CocoSettings
from prunebot.segmenter.coco_dataset import CocoInstanceDataset, find_split, load_split
from prunebot.segmenter.settings import AugmentationSettings
from prunebot.segmenter.synthetic_dataset import write_synthetic_dataset
from prunebot.segmenter.transforms import build_train_transform


def test_sim_layout_items_are_consistent(dataset):
    split = load_split(dataset, "train", CocoSettings())
    assert len(split.image_ids) == 8 and split.classes == ("cordon", "cane", "node")
    image, target = CocoInstanceDataset(split, CocoSettings(), min_size=128, max_size=160)[0]
    assert image.shape == (3, 128, 160) and image.dtype == torch.float32
    assert float(image.min()) >= 0.0 and float(image.max()) <= 1.0
    n = len(split.annotations_by_image[split.image_ids[0]])
    assert target["masks"].shape == (n, 128, 160) and target["labels"].tolist()[0] == 1
    for box, mask in zip(target["boxes"], target["masks"], strict=True):
        ys, xs = np.nonzero(mask.numpy())
        assert box.tolist() == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]


def test_augmented_boxes_follow_the_masks(dataset):
    split = load_split(dataset, "train", CocoSettings())
    transform = build_train_transform(AugmentationSettings(hflip_probability=1.0))
    plain = CocoInstanceDataset(split, CocoSettings(), min_size=128, max_size=160)
    torch.manual_seed(0)
    augmented = CocoInstanceDataset(
        split, CocoSettings(), min_size=128, max_size=160, transform=transform
    )
    _, before = plain[1]
    _, after = augmented[1]
    assert after["masks"].shape[0] >= 1
    for box, mask in zip(after["boxes"], after["masks"], strict=True):
        ys, xs = np.nonzero(mask.numpy())
        assert box.tolist() == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]
    assert not torch.equal(before["masks"][0], after["masks"][0])


def test_large_images_are_shrunk_with_their_masks(tmp_path):
    write_synthetic_dataset(tmp_path, n_train=1, n_val=0, width=640, height=512, seed=1)
    split = load_split(tmp_path, "train", CocoSettings())
    image, target = CocoInstanceDataset(split, CocoSettings(), min_size=128, max_size=160)[0]
    assert image.shape == (3, 128, 160) and target["masks"].shape[1:] == (128, 160)
    assert target["masks"].shape[0] == len(split.annotations_by_image[1])


def test_coco_layouts(dataset, tmp_path):
    coco = tmp_path / "coco"
    (coco / "annotations").mkdir(parents=True)
    shutil.copytree(dataset / "images", coco / "images" / "images")
    shutil.copy(dataset / "val.json", coco / "annotations" / "instances_val.json")
    assert find_split(coco, "val").annotations.name == "instances_val.json"
    assert len(load_split(coco, "val", CocoSettings()).image_ids) == 2
    folder = tmp_path / "folders"
    shutil.copytree(dataset / "images", folder / "val" / "images")
    shutil.copy(dataset / "val.json", folder / "val" / "_annotations.coco.json")
    assert len(load_split(folder, "val", CocoSettings()).image_ids) == 2
    with pytest.raises(TrainingDataError, match="instances_test.json"):
        find_split(coco, "test")


def test_unknown_category_is_a_clear_error(dataset, tmp_path):
    shutil.copytree(dataset, tmp_path / "d")
    doc = json.loads((tmp_path / "d" / "train.json").read_text())
    doc["categories"][1]["name"] = "leaf"
    (tmp_path / "d" / "train.json").write_text(json.dumps(doc))
    with pytest.raises(UnknownCategoryError, match="'leaf' does not exist.*available: cane"):
        load_split(tmp_path / "d", "train", CocoSettings())
    ignoring = CocoSettings(unknown_categories="ignore")
    assert load_split(tmp_path / "d", "train", ignoring).classes == ("cordon", "node")


def test_a_file_that_is_not_an_image_is_a_clear_error(dataset, tmp_path):
    shutil.copytree(dataset, tmp_path / "d")
    (tmp_path / "d" / "images" / "000002.png").write_text("not a picture")
    with pytest.raises(PrunebotError, match=r"000002.png.*not an image"):
        load_split(tmp_path / "d", "train", CocoSettings())
    (tmp_path / "d" / "images" / "000002.png").unlink()
    with pytest.raises(TrainingDataError, match="'images/000002.png' is in none of"):
        load_split(tmp_path / "d", "train", CocoSettings())

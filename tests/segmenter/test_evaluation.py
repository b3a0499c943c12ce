import contextlib
import io

import numpy as np
import pytest
from pycocotools.coco import COCO
from pycocotools.cocoeval import COCOeval

from prunebot.errors import CocoFormatError
from prunebot.perception.coco import read_json
from prunebot.perception.segmentation import CroppedMask
from prunebot.segmenter.evaluation import evaluate_results


def truth_as_results(gt):
    return [
        {k: a[k] for k in ("image_id", "category_id", "bbox", "segmentation")} | {"score": 1.0}
        for a in gt["annotations"]
    ]


def iou(a, b, size):
    fa, fb = a.to_full(*size), b.to_full(*size)
    return (fa & fb).sum() / max((fa | fb).sum(), 1)


def test_ground_truth_as_predictions_scores_one(dataset):
    gt = read_json(dataset / "train.json")
    report = evaluate_results(gt, truth_as_results(gt))
    for part in report.reports.values():
        assert part.overall.to_dict() == {"AP": 1.0, "AP50": 1.0, "AP75": 1.0, "AR100": 1.0}
        assert set(part.per_class) == {"cordon", "cane", "node"}
        assert all(m.ap == 1.0 and m.ar100 == 1.0 for m in part.per_class.values())


def test_shuffled_masks_score_zero(dataset):
    gt = read_json(dataset / "train.json")
    results = truth_as_results(gt)
    size = (gt["images"][0]["width"], gt["images"][0]["height"])
    rng = np.random.default_rng(0)
    shuffled = []
    for image in gt["images"]:
        mine = [r for r in results if r["image_id"] == image["id"]]
        masks = [CroppedMask.from_rle(r["segmentation"]) for r in mine]
        for det in mine:
            others = [
                m
                for m, d in zip(masks, mine, strict=True)
                if d["category_id"] != det["category_id"]
            ]
            mask = others[int(rng.integers(len(others)))]
            same = [
                m
                for m, d in zip(masks, mine, strict=True)
                if d["category_id"] == det["category_id"]
            ]
            assert all(iou(mask, m, size) < 0.5 for m in same)  # the premise of the test
            bbox = [mask.x0, mask.y0, mask.width, mask.height]
            shuffled.append(det | {"segmentation": mask.to_rle(*size), "bbox": bbox})
    report = evaluate_results(gt, shuffled)
    for part in report.reports.values():
        assert part.overall.ap == 0.0 and part.overall.ap50 == 0.0


def test_overall_matches_cocoeval_summary(dataset):
    gt = read_json(dataset / "train.json")
    results = truth_as_results(gt)
    for k, det in enumerate(results):
        det["score"] = 0.3 + 0.7 * ((k * 7) % 10) / 10
        if k % 3 == 0:
            det["bbox"] = [det["bbox"][0] + 3, det["bbox"][1], det["bbox"][2], det["bbox"][3]]
    report = evaluate_results(gt, results, iou_types=("bbox",))
    coco = COCO()
    coco.dataset = gt
    with contextlib.redirect_stdout(io.StringIO()):
        coco.createIndex()
        evaluator = COCOeval(coco, coco.loadRes(results), "bbox")
        evaluator.evaluate()
        evaluator.accumulate()
        evaluator.summarize()
    overall = report.reports["bbox"].overall
    assert 0.0 < overall.ap < 1.0
    assert overall.ap == pytest.approx(evaluator.stats[0])
    assert overall.ap50 == pytest.approx(evaluator.stats[1])
    assert overall.ap75 == pytest.approx(evaluator.stats[2])
    assert overall.ar100 == pytest.approx(evaluator.stats[8])


def test_no_detections_and_bad_image_ids(dataset):
    gt = read_json(dataset / "val.json")
    report = evaluate_results(gt, [])
    assert report.reports["segm"].overall.ap == 0.0
    with pytest.raises(CocoFormatError, match="image_id 999"):
        evaluate_results(
            gt, [{"image_id": 999, "category_id": 1, "bbox": [0, 0, 1, 1], "score": 1}]
        )

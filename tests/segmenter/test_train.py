import pytest
import torch

from prunebot.errors import OutputExistsError, PrunebotError, WeightsFileError
from prunebot.perception.categories import Category
from prunebot.segmenter.checkpoint import ModelMeta, load_state, load_weights, save_weights
from prunebot.segmenter.model import build_model
from prunebot.segmenter.train import ResumableBatchSampler, TrainRequest, train

from .conftest import TINY_MODEL


def run(dataset, out, settings, **kwargs):
    request = TrainRequest(data_dir=dataset, out=out, backbone="mbv3", batch=2, **kwargs)
    return train(request, settings)


def parameters(path):
    return load_weights(path).state_dict


def test_loss_falls(dataset, settings, tmp_path):
    result = run(dataset, tmp_path / "m.pt", settings, iters=8)
    losses = [log.loss for log in result.history]
    assert len(losses) == 8 and result.iterations == 8
    assert sum(losses[-3:]) / 3 < 0.85 * sum(losses[:3]) / 3
    assert result.meta.classes == (Category.CORDON, Category.CANE, Category.NODE)
    assert (tmp_path / "m.pt").is_file() and result.checkpoint.name == "iter_0000008.pt"


def test_resume_continues_from_the_checkpoint_iteration(dataset, settings, tmp_path):
    full = run(dataset, tmp_path / "full.pt", settings, iters=4)
    first = tmp_path / "full_checkpoints" / "iter_0000002.pt"
    resumed = run(dataset, tmp_path / "resumed.pt", settings, iters=4, resume=first)
    assert resumed.start_iteration == 2 and resumed.iterations == 4
    assert [log.iteration for log in resumed.history] == [3, 4]
    assert [log.lr for log in resumed.history] == [log.lr for log in full.history[2:]]
    assert resumed.history[0].loss == pytest.approx(full.history[2].loss, rel=1e-4)
    a, b = parameters(tmp_path / "full.pt"), parameters(tmp_path / "resumed.pt")
    assert all(torch.equal(a[k], b[k]) for k in a)  # bit for bit: same batches, same RNG
    again = run(
        dataset, tmp_path / "again.pt", settings, iters=4, resume=tmp_path / "full_checkpoints"
    )
    assert again.start_iteration == 4 and again.history == ()


def test_existing_out_is_kept_without_force(dataset, settings, tmp_path):
    out = tmp_path / "m.pt"
    out.write_bytes(b"precious")
    with pytest.raises(OutputExistsError, match="--force"):
        run(dataset, out, settings, iters=1)
    assert out.read_bytes() == b"precious"


def test_weights_for_another_class_count_are_refused(dataset, settings, tmp_path):
    meta = ModelMeta("mbv3", (Category.CANE, Category.NODE), TINY_MODEL)
    model = build_model("mbv3", num_classes=meta.num_classes, settings=TINY_MODEL)
    save_weights(tmp_path / "two.pt", model, meta)
    with pytest.raises(WeightsFileError, match=r"3 classes \(background, cane, node\).*has 4"):
        run(dataset, tmp_path / "m.pt", settings, iters=1, init_weights=tmp_path / "two.pt")
    with pytest.raises(WeightsFileError, match="backbone 'mbv3', not 'r50'"):
        load_weights(tmp_path / "two.pt", backbone="r50")
    bare = tmp_path / "bare.pt"
    torch.save(model.state_dict(), bare)
    with pytest.raises(WeightsFileError, match="weights are for 3 classes; the data has 4"):
        load_weights(bare, classes=(Category.CORDON, Category.CANE, Category.NODE))
    other = build_model("mbv3", num_classes=4, settings=TINY_MODEL)
    with pytest.raises(WeightsFileError, match="do not fit"):
        load_state(other, model.state_dict(), source="two.pt")


def test_a_file_that_is_not_weights_is_refused(tmp_path):
    junk = tmp_path / "junk.pt"
    junk.write_text("hello")
    with pytest.raises(WeightsFileError, match="not a torch weights file"):
        load_weights(junk)
    with pytest.raises(PrunebotError, match="does not exist"):
        load_weights(tmp_path / "missing.pt")


def test_resumable_batches_skip_exactly_the_used_ones():
    data = list(range(7))
    sampler = torch.utils.data.DistributedSampler(data, num_replicas=1, rank=0, seed=5)
    full = list(ResumableBatchSampler(sampler, batch_size=3, start=0, total=8))
    tail = list(ResumableBatchSampler(sampler, batch_size=3, start=5, total=8))
    assert tail == full[5:] and len(full) == 8
    assert sorted(i for batch in full[:3] for i in batch) == data

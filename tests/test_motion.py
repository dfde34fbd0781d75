"""Motion since the previous frame: per-region features, read only by models built with them,
cached for stage two from the previous frame of the same episode, kept by the policy."""

import numpy as np
import pytest
import torch
from helpers import model_inputs

import hri_demo.policies.learned as learned
from hri_demo.cli.generate_data import main as generate_data
from hri_demo.data.dataset import SimDataset
from hri_demo.model.backbone import feature_channels
from hri_demo.model.config import ModelConfig
from hri_demo.model.inputs import CLASSES
from hri_demo.model.regions import MOTION_SCALE, motion_features
from hri_demo.model.relation import CooccurrenceCounts
from hri_demo.model.vilingmmt import ViLingMMT, save_checkpoint
from hri_demo.model.vocabulary import SPECIALS, Vocabulary
from hri_demo.training.stages import cache_split, collate, prior_from, train_encoder_decoder

SIZE = 128


def test_a_box_is_matched_to_the_nearest_box_of_its_class_in_the_previous_frame():
    # the class-7 box is nearer the first box than either class-3 box, and is no match for it
    before = torch.tensor([[0.0, 0, 10, 10], [50, 50, 60, 60], [54, 54, 60, 60]])
    before_classes = torch.tensor([3, 3, 7])
    now = torch.tensor([[52.0, 50, 64, 62], [0, 0, 8, 8]])  # class 3 near the second, class 5
    got = motion_features(now, torch.tensor([3, 5]), before, before_classes, SIZE)
    # centre (55, 55) -> (58, 56), size (10, 10) -> (12, 12)
    want = torch.tensor([3.0, 1, 2, 2]) * MOTION_SCALE / SIZE
    assert torch.allclose(got[0, :4], want) and got[0, 4] == 1
    assert torch.equal(got[1], torch.zeros(5))  # class 5 was not seen before: new


def test_without_a_previous_frame_every_box_is_new():
    now = torch.tensor([[0.0, 0, 8, 8]])
    assert torch.equal(motion_features(now, torch.tensor([1]), None, None, SIZE), torch.zeros(1, 5))
    empty = torch.zeros(0, 4)
    none = motion_features(now, torch.tensor([1]), empty, torch.zeros(0), SIZE)
    assert torch.equal(none, torch.zeros(1, 5))
    assert motion_features(empty, torch.zeros(0), now, torch.tensor([1]), SIZE).shape == (0, 5)


def test_motion_is_read_only_by_models_built_with_it():
    cfg = ModelConfig.tiny(vocab_size=50, robot_state=True)
    inputs = model_inputs(cfg)
    still = [torch.zeros(3, 5), torch.zeros(3, 5)]
    moved = [torch.tensor([[0.5, 0, 0, 0, 1]] * 3), torch.zeros(3, 5)]
    with torch.no_grad():
        torch.manual_seed(0)
        model = ViLingMMT(ModelConfig.tiny(vocab_size=50, robot_state=True, motion=True)).eval()
        a = model(*inputs, None, None, moved)
        b = model(*inputs, None, None, still)
        assert not torch.allclose(a[0], b[0]) and torch.equal(a[1], b[1])  # per frame
        assert torch.equal(model(*inputs), b)  # none given: every region new
        blind = ViLingMMT(cfg).eval()
        assert blind.regions.motion is None
        assert torch.equal(blind(*inputs, None, None, moved), blind(*inputs))


@pytest.fixture(scope="module")
def data(tmp_path_factory):

    root = tmp_path_factory.mktemp("data")
    args = ["--split", "train", "--episodes", "2", "--out", str(root), "--workers", "1"]
    assert generate_data(args) == 0
    return root


def test_stage_two_caches_motion_from_the_previous_frame_of_the_same_episode(data):

    cfg = ModelConfig.tiny(vocab_size=60, motion=True)
    model = ViLingMMT(cfg).eval()
    split = SimDataset(data, "train")
    vocab = Vocabulary((*SPECIALS, *(f"w{i}" for i in range(60 - len(SPECIALS)))))
    # scripted detections: a person one pixel further right each frame, a cup every other one
    detected = []
    for j in range(len(split)):
        boxes, classes = [[float(j), 0, j + 10, 20]], [18]
        if j % 2:
            boxes, classes = [*boxes, [30.0, 30, 36, 36]], [*classes, 2]
        pooled = torch.ones(len(boxes), feature_channels(cfg)[0])
        detected.append((torch.tensor(boxes), torch.tensor(classes), pooled))
    cached = cache_split(model, split, vocab, prior_from(detected), detected)
    episodes = [e for e, _ in split.index]
    assert len(set(episodes)) == 2
    step = torch.tensor([MOTION_SCALE / cfg.image_size, 0, 0, 0, 1])
    for j, item in enumerate(cached):
        first = j == 0 or episodes[j - 1] != episodes[j]
        assert torch.allclose(item.motion[0], torch.zeros(5) if first else step)
        if j % 2:  # the cup was not seen in the frame before
            assert torch.equal(item.motion[1], torch.zeros(5))
    assert collate(cached[:4])[7] == [c.motion for c in cached[:4]]
    before = model.regions.motion.weight.clone()
    rng = np.random.default_rng(0)
    train_encoder_decoder(model, cached[:8], 1, 4, 1e-2, rng, lambda row: None)
    assert not torch.equal(before, model.regions.motion.weight)  # stage two learns from it


def test_the_policy_reads_motion_since_its_previous_decision(tmp_path, monkeypatch):

    cfg = ModelConfig.tiny(vocab_size=40, robot_state=True, motion=True)
    vocab = [*SPECIALS, *(f"w{i}" for i in range(40 - len(SPECIALS)))]
    prior = CooccurrenceCounts.zeros(len(CLASSES)).to_dict()
    path = tmp_path / "m.pt"
    save_checkpoint(path, ViLingMMT(cfg), vocab, prior)
    policy = learned.ViLingPolicy(path, near_words=0)
    # the detector's output scripted per frame: a person walking right, a cup appearing
    scripted = [
        (torch.tensor([[10.0, 10, 20, 40]]), torch.tensor([18])),
        (torch.tensor([[14.0, 10, 24, 40], [30, 30, 36, 36]]), torch.tensor([18, 2])),
        (torch.tensor([[30.0, 30, 36, 36], [20, 10, 30, 40]]), torch.tensor([2, 18])),
    ]
    c3 = feature_channels(cfg)[0]
    frame = iter(scripted * 2)
    monkeypatch.setattr(
        learned,
        "detections",
        lambda model, images: [(b, c, torch.zeros(len(b), c3)) for b, c in [next(frame)]],
    )
    seen = []
    real = policy.memories
    monkeypatch.setattr(policy, "memories", lambda *a: seen.append(a[-1]) or real(*a))
    image = np.zeros((64, 64, 3), np.uint8)
    for episode in range(2):
        policy.reset(None, np.random.default_rng(episode))
        for _ in scripted:
            policy.describe(image, "")
    assert len(seen) == 6 and not seen[0].any() and not seen[3].any()  # an episode's first frame
    for i in (1, 2):
        want = motion_features(*scripted[i], *scripted[i - 1], cfg.image_size)
        assert torch.equal(seen[i], want) and torch.equal(seen[i + 3], want)
    assert seen[1][0, 0] > 0 and seen[1][1, 4] == 0 and seen[2][0].abs()[:4].sum() == 0

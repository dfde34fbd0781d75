"""Training augmentations and the tokens stage two's loss reads (hri_demo.training.augment,
stages)."""

import numpy as np
import pytest
import torch

from hri_demo.model.inputs import SEP_ID, UNK_ID
from hri_demo.model.language import PAD_ID
from hri_demo.training.augment import Randomisation, mask_words, randomise
from hri_demo.training.stages import IGNORED, Cached, collate, ignore_move, segments, token_loss

BOS, EOS = 1, 2


def _words(rows=200, length=30):
    g = torch.Generator().manual_seed(0)
    words = torch.randint(5, 50, (rows, length), generator=g)
    words[:, -5:] = PAD_ID  # padded tail
    return words


def test_mask_words_with_rate_zero_changes_nothing():
    words = _words()
    assert torch.equal(mask_words(words, np.random.default_rng(0), UNK_ID, 0.0, PAD_ID), words)


def test_mask_words_masks_a_spread_of_rates_and_never_padding():
    words = _words()
    masked = mask_words(words, np.random.default_rng(0), UNK_ID, 0.8, PAD_ID)
    assert torch.equal(masked[:, -5:], words[:, -5:])  # padding kept
    changed = masked != words
    assert torch.all(masked[changed] == UNK_ID)
    per_row = changed[:, :-5].float().mean(1)  # share masked per row
    assert 0.3 < per_row.mean() < 0.5  # E = 0.4 for U(0, 0.8)
    assert per_row.min() < 0.1 and per_row.max() > 0.6  # some rows nearly clean, some mostly unk


def test_mask_words_is_reproducible_from_the_generator():
    words = _words()
    a = mask_words(words, np.random.default_rng(3), UNK_ID, 0.8, PAD_ID)
    b = mask_words(words, np.random.default_rng(3), UNK_ID, 0.8, PAD_ID)
    assert torch.equal(a, b)


def _square(x0=20, y0=24, side=12):
    image = np.zeros((64, 64, 3), dtype=np.uint8)
    image[y0 : y0 + side, x0 : x0 + side] = 255
    return image, torch.tensor([[3.0, x0, y0, x0 + side, y0 + side]])


GEOMETRY_ONLY = Randomisation(
    probability=1.0, brightness=0, contrast=0, saturation=0, hue=0, gain=0
)


@pytest.mark.parametrize("seed", range(8))
def test_randomise_moves_each_box_with_the_image(seed):
    image, boxes = _square()
    out, moved = randomise(image, boxes, np.random.default_rng(seed), GEOMETRY_ONLY)
    ys, xs = np.nonzero(out[..., 0] > 127)
    seen = torch.tensor([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], dtype=torch.float32)
    assert moved.shape == (1, 5) and moved[0, 0] == 3  # the class is kept
    assert torch.allclose(moved[0, 1:], seen, atol=2.0)  # the box covers the moved square
    assert not torch.allclose(moved[0, 1:], boxes[0, 1:], atol=0.5)  # and it did move


def test_randomise_changes_colours_and_keeps_the_image_format():
    image, boxes = _square()
    image[:] = 120
    out, _ = randomise(image, boxes, np.random.default_rng(0), Randomisation(probability=1.0))
    assert out.shape == image.shape and out.dtype == np.uint8
    assert np.abs(out.astype(int) - image).mean() > 3


def test_randomise_is_reproducible_and_leaves_the_global_torch_stream_alone():
    image, boxes = _square()
    state = torch.random.get_rng_state()
    a = randomise(image, boxes, np.random.default_rng(5), Randomisation(probability=1.0))
    b = randomise(image, boxes, np.random.default_rng(5), Randomisation(probability=1.0))
    assert np.array_equal(a[0], b[0]) and torch.equal(a[1], b[1])
    assert torch.equal(state, torch.random.get_rng_state())


def test_randomise_without_boxes_and_with_probability_zero():
    image, boxes = _square()
    out, none = randomise(image, None, np.random.default_rng(1), Randomisation(probability=1.0))
    assert none is None and out.shape == image.shape
    same = randomise(image, boxes, np.random.default_rng(1), Randomisation(probability=0.0))
    assert same[0] is image and same[1] is boxes


def test_segments_mark_description_intent_and_suggestion():
    # <bos> a b <sep> c d <sep> e <eos>: predicted tokens are everything after <bos>
    target = [BOS, 10, 11, SEP_ID, 12, 13, SEP_ID, 14, EOS]
    assert segments(target).tolist() == [0, 0, 1, 1, 1, 2, 2, 2]


def _cached(target, segment):
    return Cached(
        torch.zeros(1, 4), torch.zeros(1, 4), torch.zeros(1, dtype=torch.long),
        torch.zeros(2, 2), torch.tensor([5]), torch.tensor(target), segment,
    )  # fmt: skip


def test_an_ignored_move_is_fed_to_the_decoder_but_left_out_of_the_loss():
    target = [BOS, 10, 11, SEP_ID, 12, SEP_ID, 14, EOS]
    ignored = ignore_move(segments(target))
    assert ignored.tolist() == [0, 0, 1, 1, IGNORED, IGNORED, IGNORED]
    *_, t_in, t_out, _ = collate([_cached(target, segments(target)), _cached(target, ignored)])
    assert t_in[0].tolist() == t_in[1].tolist() == target[:-1]  # teacher forcing unchanged
    assert t_out[0].tolist() == target[1:]
    assert t_out[1].tolist() == [10, 11, SEP_ID, 12, PAD_ID, PAD_ID, PAD_ID]
    g = torch.Generator().manual_seed(0)
    logits = torch.randn(2, 7, 20, generator=g)  # (B, T, V)
    changed = logits.clone()
    changed[1, 4:] += torch.randn(3, 20, generator=g) * 5  # the ignored move's logits only
    loss = token_loss(logits, t_out).item()
    assert token_loss(changed, t_out).item() == pytest.approx(loss)
    changed[0, 4:] += torch.randn(3, 20, generator=g) * 5  # the same, where the move is learned
    assert token_loss(changed, t_out).item() != pytest.approx(loss)


def test_skipping_unknown_words_leaves_the_known_ones_and_never_an_empty_input():
    from hri_demo.model.inputs import utterance_ids
    from hri_demo.model.vocabulary import Vocabulary

    vocab = Vocabulary.build(["get the cup"])
    unk = vocab.ids["<unk>"]
    ids = [vocab.ids[w] for w in ("get", "the", "cup")]
    assert utterance_ids(vocab, "please get the blue cup", 64).tolist() == [
        unk, ids[0], ids[1], unk, ids[2]
    ]  # fmt: skip
    assert utterance_ids(vocab, "please get the blue cup", 64, skip_unknown=True).tolist() == ids
    assert utterance_ids(vocab, "please now", 64, skip_unknown=True).tolist() == [unk]
    assert utterance_ids(vocab, "get the blue cup", 2, skip_unknown=True).tolist() == ids[1:]

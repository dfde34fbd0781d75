"""Unit tests of ViLing-MMT's parts: relation counts/matrix/encoder, language embedding,
co-attention, decoder and the output-sequence parser."""

import math

import numpy as np
import pytest
import torch

from hri_demo.model.coattention import CoattentionEncoder
from hri_demo.model.config import ModelConfig
from hri_demo.model.decoder import Decoder, join_memory
from hri_demo.model.language import LanguageEmbedding, sinusoidal_encoding
from hri_demo.model.relation import CooccurrenceCounts, RelationEncoder, relation_matrix
from hri_demo.model.suggestion import (
    SEP,
    as_move,
    decode_words,
    encode_words,
    format_target,
    parse_output,
    target_words,
)
from hri_demo.vocab.actions import Move
from hri_demo.vocab.catalog import DESTINATIONS, OBJECTS
from hri_demo.vocab.text import NEUTRAL_INTENT

torch.set_num_threads(1)
CFG = ModelConfig.tiny(num_classes=4, vocab_size=50, dropout=0.0)


def hand_counts() -> CooccurrenceCounts:
    c = CooccurrenceCounts.zeros(4)
    for frame in ([0, 1], [0, 0], [1, 2], []):  # class 3 never seen; repeats count once
        c.add_frame(frame)
    return c


# --- relation -----------------------------------------------------------------------------------


def test_counts_by_hand():
    c = hand_counts()
    assert c.n.tolist() == [2, 2, 1, 0]
    assert c.nn[0, 1] == c.nn[1, 0] == 1 and c.nn[1, 2] == 1 and c.nn[0, 2] == 0
    assert np.diag(c.nn).tolist() == c.n.tolist()


def test_relation_matrix_by_hand():
    w = relation_matrix(hand_counts())
    expected = np.zeros((4, 4))
    expected[0, 1] = expected[1, 0] = 1 / (2 * 2)
    expected[1, 2] = expected[2, 1] = 1 / (2 * 1)
    expected[0, 0], expected[1, 1], expected[2, 2] = 1 / 2, 1 / 2, 1 / 1  # w(c, c) = 1 / N(c)
    np.testing.assert_allclose(w, expected, rtol=1e-6)
    np.testing.assert_array_equal(w, w.T)
    assert not w[3].any() and not w[:, 3].any()


def test_counts_add_and_round_trip():
    prior, episode = hand_counts(), CooccurrenceCounts.zeros(4)
    episode.add_frame([2, 3])
    total = prior + episode
    assert total.n.tolist() == [2, 2, 2, 1] and total.nn[2, 3] == 1 and total.nn[1, 2] == 1
    assert prior.n.tolist() == [2, 2, 1, 0]  # operands unchanged
    back = CooccurrenceCounts.from_dict(total.to_dict())
    np.testing.assert_array_equal(back.n, total.n)
    np.testing.assert_array_equal(back.nn, total.nn)
    with pytest.raises(ValueError):
        total + CooccurrenceCounts.zeros(3)


def test_counts_from_histories():
    names = ("cup", "kettle", "person", "sink_thing")
    c = CooccurrenceCounts.from_histories(
        [("cup", "kettle"), ("cup",), ("kettle", "person"), ()], names
    )
    np.testing.assert_array_equal(c.nn, hand_counts().nn)
    with pytest.raises(KeyError):
        CooccurrenceCounts.from_histories([("spaceship",)], names)


def test_relation_encoder_token_and_scale_invariance():
    enc = RelationEncoder(CFG).eval()
    c = hand_counts()
    big = CooccurrenceCounts(c.n * 10, c.nn * 10)  # every weight / 10
    m = torch.from_numpy(np.stack([relation_matrix(c), relation_matrix(big), np.zeros((4, 4))]))
    out = enc(m.float())
    assert out.shape == (3, 1, CFG.d_model) and torch.isfinite(out).all()
    torch.testing.assert_close(out[0], out[1])


# --- language -----------------------------------------------------------------------------------


def test_sinusoidal_encoding_values():
    d = 6
    pe = sinusoidal_encoding(10, d)
    assert pe.shape == (10, d)
    for pos in (0, 1, 7):
        for i in range(d // 2):
            angle = pos / 10000 ** (2 * i / d)
            assert pe[pos, 2 * i].item() == pytest.approx(math.sin(angle), abs=1e-6)
            assert pe[pos, 2 * i + 1].item() == pytest.approx(math.cos(angle), abs=1e-6)


def test_language_embedding_mask():
    emb = LanguageEmbedding(CFG).eval()
    tokens = torch.tensor([[5, 6, 0, 0], [7, 0, 0, 0]])
    x, mask = emb(tokens)
    assert x.shape == (2, 4, CFG.d_model)
    assert mask.tolist() == [[False, False, True, True], [False, True, True, True]]


# --- co-attention -------------------------------------------------------------------------------


def streams(b=2, v=3, n=5):
    g = torch.Generator().manual_seed(0)
    vis = torch.randn(b, v, CFG.d_model, generator=g)
    lang = torch.randn(b, n, CFG.d_model, generator=g)
    vmask = torch.zeros(b, v, dtype=torch.bool)
    lmask = torch.zeros(b, n, dtype=torch.bool)
    return vis, vmask, lang, lmask


def noise(x):
    """Random, not constant: LayerNorm would cancel a constant shift of a token."""
    return torch.randn(x.shape, generator=torch.Generator().manual_seed(1))


@torch.no_grad()
def test_coattention_mixes_streams():
    torch.manual_seed(0)
    enc = CoattentionEncoder(CFG).eval()
    vis, vmask, lang, lmask = streams()
    v1, l1 = enc(vis, vmask, lang, lmask)
    assert v1.shape == vis.shape and l1.shape == lang.shape
    v2, _ = enc(vis, vmask, lang + noise(lang), lmask)
    _, l2 = enc(vis + noise(vis), vmask, lang, lmask)
    assert not torch.allclose(v1, v2) and not torch.allclose(l1, l2)


@torch.no_grad()
def test_no_coattention_keeps_streams_apart():
    torch.manual_seed(0)
    enc = CoattentionEncoder(ModelConfig.tiny(dropout=0.0, coattention_layers=0)).eval()
    vis, vmask, lang, lmask = streams()
    v1, l1 = enc(vis, vmask, lang, lmask)
    v2, _ = enc(vis, vmask, lang + noise(lang), lmask)
    _, l2 = enc(vis + noise(vis), vmask, lang, lmask)
    torch.testing.assert_close(v1, v2)
    torch.testing.assert_close(l1, l2)


@torch.no_grad()
def test_padding_does_not_leak():
    torch.manual_seed(0)
    enc = CoattentionEncoder(CFG).eval()
    vis, vmask, lang, lmask = streams()
    vmask[:, 2], lmask[0, 3:] = True, True
    v1, l1 = enc(vis, vmask, lang, lmask)
    vis2, lang2 = vis.clone(), lang.clone()
    vis2[:, 2] += 5.0 * noise(vis2[:, 2])
    lang2[0, 3:] -= 5.0 * noise(lang2[0, 3:])
    v2, l2 = enc(vis2, vmask, lang2, lmask)
    torch.testing.assert_close(v1, v2)
    torch.testing.assert_close(l1, l2)
    assert not v1[:, 2].any() and not l1[0, 3:].any()  # padding outputs are 0


@torch.no_grad()
def test_all_padding_stream_is_finite():
    torch.manual_seed(0)
    enc = CoattentionEncoder(CFG).eval()
    vis, vmask, lang, lmask = streams()
    lmask[:] = True  # no words said yet
    v, lang_out = enc(vis, vmask, lang, lmask)
    assert torch.isfinite(v).all() and not lang_out.any()
    memory, mask = join_memory(v, torch.ones_like(vmask), lang_out, lmask)  # all padding
    logits = Decoder(CFG).eval()(torch.tensor([[1, 5]] * 2), memory, mask)
    assert torch.isfinite(logits).all()


# --- decoder ------------------------------------------------------------------------------------


@torch.no_grad()
def test_decoder_is_causal():
    torch.manual_seed(0)
    dec = Decoder(CFG).eval()
    memory, mask = (
        torch.randn(2, 4, CFG.d_model),
        torch.tensor([[False] * 4, [False] * 2 + [True] * 2]),
    )
    tokens = torch.tensor([[1, 8, 9, 10, 11], [1, 12, 13, 14, 15]])
    logits = dec(tokens, memory, mask)
    assert logits.shape == (2, 5, CFG.vocab_size)
    changed = tokens.clone()
    changed[:, 3] = 20
    logits2 = dec(changed, memory, mask)
    torch.testing.assert_close(logits[:, :3], logits2[:, :3])
    assert not torch.allclose(logits[:, 3:], logits2[:, 3:])


@torch.no_grad()
def test_greedy_decode_shape():
    torch.manual_seed(0)
    dec = Decoder(CFG).eval()
    out = dec.greedy_decode(
        torch.randn(3, 4, CFG.d_model),
        torch.zeros(3, 4, dtype=torch.bool),
        bos_id=1,
        eos_id=2,
        max_len=7,
    )
    assert out.dtype == torch.long and out.shape[0] == 3 and 1 <= out.shape[1] <= 7
    assert ((out >= 0) & (out < CFG.vocab_size)).all() and not (out == 1).any()
    with pytest.raises(ValueError):
        dec.greedy_decode(
            torch.randn(1, 4, CFG.d_model),
            torch.zeros(1, 4, dtype=torch.bool),
            1,
            2,
            max_len=CFG.max_output_tokens + 1,
        )


class Rigged(Decoder):
    """Row 0 says 7, then <eos> at its third token; row 1 says 7 forever."""

    def step(self, token, position, states):
        logits = torch.zeros(len(token), CFG.vocab_size)
        logits[:, 7] = 1.0
        if position == 2:
            logits[0, 2] = 5.0
        return logits


@pytest.mark.parametrize(
    "chunks", [(1,) * 7, (5, 3)], ids=["one token at a time", "several at once"]
)
def test_incremental_decoding_equals_the_full_forward(chunks):
    torch.manual_seed(3)
    dec = Decoder(CFG).eval()
    memory, mask = torch.randn(2, 5, CFG.d_model), torch.zeros(2, 5, dtype=torch.bool)
    mask[1, 3:] = True
    tokens = torch.randint(3, CFG.vocab_size, (2, sum(chunks)))
    with torch.no_grad():
        full = dec(tokens, memory, mask)  # (B, T, V)
        states, parts, at = dec.start(memory, mask), [], 0
        for n in chunks:
            part = tokens[:, at : at + n]
            parts.append(
                dec.step(part[:, 0], at, states)[:, None]
                if n == 1
                else dec.extend(part, at, states)
            )
            at += n
    assert torch.allclose(full, torch.cat(parts, 1), atol=1e-5)


def test_greedy_decode_stops_at_eos():
    memory, mask = torch.zeros(2, 1, CFG.d_model), torch.zeros(2, 1, dtype=torch.bool)
    out = Rigged(CFG).greedy_decode(memory, mask, bos_id=1, eos_id=2, max_len=6)
    assert out.tolist() == [[7, 7, 2, 0, 0, 0], [7] * 6]
    out = Rigged(CFG).greedy_decode(memory[:1], mask[:1], bos_id=1, eos_id=2, max_len=6)
    assert out.tolist() == [[7, 7, 2]]  # stops once every row has ended


# --- suggestion format and parser -------------------------------------------------------------


def test_specials_match_dataset():
    from hri_demo.model import suggestion
    from hri_demo.model.vocabulary import SPECIALS

    assert (suggestion.PAD, suggestion.BOS, suggestion.EOS, suggestion.UNK, SEP) == SPECIALS


@pytest.mark.parametrize("obj", OBJECTS)
def test_every_move_round_trips(obj):
    for dest in DESTINATIONS:
        text = format_target(
            "The cup is on the left counter.", "making tea", f"move({obj}, {dest})"
        )
        parsed = parse_output(text.split())
        assert parsed == parse_output(
            target_words("the cup is on the left counter", "making tea", Move(obj, dest))
        )
        assert parsed.move == Move(obj, dest) and parsed.parse_ok
        assert parsed.intent == "making tea"
        assert parsed.description == "the cup is on the left counter"


def test_surface_form():
    text = format_target("A jar.", "", Move("coffee_jar", "counter_left"))
    assert text == f"a jar {SEP} {NEUTRAL_INTENT} {SEP} move coffee jar to counter left"
    parsed = parse_output(text.split() + ["<eos>", "junk"])
    assert parsed.intent == "" and parsed.move == Move("coffee_jar", "counter_left")


def test_none_parses():
    for s in (None, "none", ""):
        parsed = parse_output(format_target("nothing here", "the person is making tea", s).split())
        assert parsed.move is None and parsed.parse_ok and parsed.intent == "making tea"


@pytest.mark.parametrize(
    "suggestion",
    [
        "move spaceship to sink",  # unknown object
        "move cup to garden",  # unknown place
        "move cup to",  # missing destination
        "move cup",  # missing "to" and destination
        "move cup to sink please",  # extra words
        "please move cup to sink",
        "move cup to counter",  # half a place name
        "none please",
        "",
        "move cup to sink to sink",
        "move <unk> to sink",
    ],
)
def test_malformed_suggestions_rejected(suggestion):
    words = ["a", "cup", SEP, "making", "tea", SEP, *suggestion.split()]
    parsed = parse_output(words)
    assert parsed.move is None and not parsed.parse_ok


def test_missing_or_extra_separators_rejected():
    for words in (
        "a cup making tea move cup to sink",
        f"a cup {SEP} making tea move cup to sink",
        f"a cup {SEP} making tea {SEP} move cup to sink {SEP}",
        f"a cup {SEP} {SEP} making tea {SEP} move cup to sink",
    ):
        parsed = parse_output(words.split())
        assert parsed.move is None and not parsed.parse_ok


def test_as_move_rejects_unknown():
    assert as_move("move(cup, sink)") == Move("cup", "sink")
    with pytest.raises(ValueError):
        as_move("move(spaceship, sink)")


class Vocab:
    def __init__(self, words):
        self.words = tuple(words)
        self.ids = {w: i for i, w in enumerate(self.words)}


def test_encode_decode_words():
    vocab = Vocab(["<pad>", "<bos>", "<eos>", "<unk>", "<sep>", "a", "cup", "none"])
    words = ["a", "cup", SEP, "zebra", SEP, "none"]
    ids = encode_words(words, vocab)
    assert ids == [5, 6, 4, 3, 4, 7]
    assert decode_words([1, *ids, 2, 5, 0], vocab) == ["a", "cup", SEP, "<unk>", SEP, "none"]


@torch.no_grad()
def test_decoding_from_a_draft_gives_the_greedy_output():
    torch.manual_seed(5)
    dec = Decoder(CFG).eval()
    memory, mask = torch.randn(1, 5, CFG.d_model), torch.zeros(1, 5, dtype=torch.bool)
    plain = dec.greedy_decode(memory, mask, bos_id=1, eos_id=2, max_len=20)[0].tolist()
    wrong_token = [(t + 1) % CFG.vocab_size or 3 for t in plain]
    drafts = {
        "the output itself": plain,
        "a different middle": plain[:3] + wrong_token[3:4] + plain[4:],
        "too short": plain[:2],
        "all different": wrong_token,
        "longer than the output": plain + [5, 6, 7],
        "a token inserted": plain[:3] + wrong_token[3:4] + plain[3:],
        "a token left out": plain[:3] + plain[4:],
        "two halves swapped": plain[8:] + plain[:8],
    }
    for name, draft in drafts.items():
        got = dec.greedy_decode(memory, mask, bos_id=1, eos_id=2, max_len=20, draft=draft)
        assert got[0].tolist() == plain, name
    for limit in (1, 5, len(plain) - 1):  # a draft as long as or longer than max_len
        short = dec.greedy_decode(memory, mask, bos_id=1, eos_id=2, max_len=limit)[0].tolist()
        got = dec.greedy_decode(memory, mask, bos_id=1, eos_id=2, max_len=limit, draft=plain)
        assert got[0].tolist() == short


class _Scripted:
    """A stand-in decoder whose greedy token at output position i is ``script[i]`` whatever it
    read; it counts its passes and checks that every pass starts where the kept states end."""

    def __init__(self, script: list[int], vocab: int = 50):
        self.script, self.vocab, self.max_len, self.passes = script, vocab, 20, 0

    def start(self, memory, mask):
        return {"kept": 0}

    def extend(self, tokens, position, state):
        assert position == state["kept"], "a pass must start where the kept positions end"
        self.passes += 1
        t = tokens.shape[1]
        state["kept"] = position + t
        logits = torch.full((1, t, self.vocab), -1.0)
        for i in range(t):
            logits[0, i, self.script[min(position + i, len(self.script) - 1)]] = 1.0
        return logits

    def step(self, token, position, state):
        return self.extend(token[:, None], position, state)[:, 0]

    def truncate(self, state, positions):
        assert positions <= state["kept"]
        state["kept"] = positions


@pytest.mark.parametrize(
    "edit, most_passes",
    [
        (lambda s: s, 1),
        (lambda s: s[:4] + [40] + s[4:], 3),  # gained a token: 4 kept, then met again
        (lambda s: s[:4] + s[5:], 3),  # lost a token
        (lambda s: s[:4] + [40, 41] + s[6:], 4),  # two tokens changed
        (lambda s: [], 14),  # no draft: token by token
    ],
)
def test_a_draft_is_met_again_after_a_changed_phrase(edit, most_passes):
    from hri_demo.model.decoder import greedy_decode

    script = [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 2]  # ends with <eos> (2)
    dec = _Scripted(script)
    memory, mask = torch.zeros(1, 1, 4), torch.zeros(1, 1, dtype=torch.bool)
    got = greedy_decode([dec], [memory], [mask], 1, 2, draft=edit(script))[0].tolist()
    assert got == script and dec.passes <= most_passes


@torch.no_grad()
def test_ensemble_decoding_picks_the_highest_mean_log_probability():
    from hri_demo.model.decoder import greedy_decode

    torch.manual_seed(7)
    decoders = [Decoder(CFG).eval(), Decoder(CFG).eval()]
    memories = [torch.randn(1, 5, CFG.d_model), torch.randn(1, 3, CFG.d_model)]
    masks = [torch.zeros(1, 5, dtype=torch.bool), torch.zeros(1, 3, dtype=torch.bool)]
    members = list(zip(decoders, memories, masks, strict=True))
    got = greedy_decode(decoders, memories, masks, bos_id=1, eos_id=2, max_len=12)[0].tolist()
    tokens = [1]  # by hand: full forward passes, mean of log-softmax, argmax over 2..V-1
    for _ in range(12):
        fed = torch.tensor([tokens])
        logp = [d(fed, m, k)[0, -1].log_softmax(-1) for d, m, k in members]
        tokens.append(int(torch.stack(logp).mean(0)[2:].argmax()) + 2)
        if tokens[-1] == 2:
            break
    assert got == tokens[1:]
    singles = [d.greedy_decode(m, k, 1, 2, 12)[0].tolist() for d, m, k in members]
    assert singles[0] != singles[1]  # the members alone disagree: the test can tell them apart
    for draft in (got, got[:4], singles[0], singles[1]):
        again = greedy_decode(decoders, memories, masks, 1, 2, 12, draft=draft)[0].tolist()
        assert again == got

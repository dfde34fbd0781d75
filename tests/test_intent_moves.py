"""The ``intent_moves`` table (what the teacher did unasked under each intent) and the learned
policy's rule that reads it: a move outside the table under the model's own intent waits for a
request."""

import numpy as np
import pytest
import torch

from hri_demo.model.suggestion import ParsedOutput
from hri_demo.policies.learned import CHECKPOINTS
from hri_demo.policies.options import UnknownPolicyError
from hri_demo.policies.registry import make_policy
from hri_demo.policies.requests import asked, parse_request
from hri_demo.training.moves import merged, unasked_moves
from hri_demo.vocab.actions import Move

CUP, MUG, MILK = (
    Move("cup", "counter_left"),
    Move("mug", "counter_left"),
    Move("milk", "counter_right"),
)


def _record(intent, suggestion, utterances=""):
    return {
        "intent": intent,
        "suggestion": suggestion and str(suggestion),
        "utterances": utterances,
    }


def test_the_table_holds_the_teachers_unasked_moves_under_each_known_intent():
    episodes = [
        {
            "records": [
                _record("", CUP),  # before the cue: no intent to file it under
                _record("making tea", CUP),
                _record("making tea", None),
                _record("Making tea", CUP, "I'll boil the kettle."),  # the same key
                _record("making tea", MILK, "Tea. Could you put the milk on the right counter?"),
                _record("making tea", MILK, "I'd like the milk on the counter on the right."),
            ]
        },
        {
            "records": [
                _record("making coffee", MUG, "Coffee time."),
                _record("making coffee", MILK),
            ]
        },
    ]
    table = unasked_moves(episodes)
    assert table == {
        "making coffee": [["milk", "counter_right"], ["mug", "counter_left"]],
        "making tea": [["cup", "counter_left"]],  # the milk was asked for both times
    }
    more = {"making tea": [["spoon", "tray"]], "packing a lunch": [["knife", "counter_left"]]}
    both = merged(table, None, more)
    assert both["making tea"] == [["cup", "counter_left"], ["spoon", "tray"]]
    assert list(both) == ["making coffee", "making tea", "packing a lunch"]


def test_asked_reads_the_last_sentence_with_or_without_a_requests_words():
    assert asked(MILK, "Hello. Could you put the milk on the right counter?")
    assert asked(MILK, "I'd like the milk on the counter on the right, if you could.")
    assert not asked(MILK, "Could you put the milk on the right counter? Thanks.")  # not the last
    assert not asked(MILK, "Could you put the milk on the tray?")  # another place
    assert not asked(MILK, "I need the milk.")  # no place
    assert not asked(MILK, "")


@pytest.fixture(scope="module")
def with_table(tmp_path_factory):
    """The shipped checkpoint with a table: cup and sugar unasked under making tea."""
    blob = torch.load(CHECKPOINTS["vilingmmt"], weights_only=True)
    blob["extra"]["intent_moves"] = {"making tea": [["cup", "counter_left"]]}
    path = tmp_path_factory.mktemp("ckpt") / "table.pt"
    torch.save(blob, path)
    return path


def _started(name, proposals, tasks):
    """The moves ``name`` starts when its model proposes (move, utterances) in turn, idle."""
    policy = make_policy(name)
    policy.reset(tasks["make_tea"], np.random.default_rng(0))
    outputs = iter(ParsedOutput("", "making tea", m, True) for m, _ in proposals)
    policy.describe = lambda *a: next(outputs)
    return [
        policy.act({"image": None, "utterances": u, "robot_busy": False}).move for _, u in proposals
    ]


def test_a_move_outside_the_table_waits_until_the_person_asks_for_it(with_table, tasks):
    ask = "Tea. Could you put the milk on the right counter?"
    proposals = [(MUG, ""), (CUP, ""), (MILK, "Tea."), (MILK, ask), (MUG, ask)]
    on = _started(f"vilingmmt={with_table}:agree=1", proposals, tasks)  # on: the file has one
    assert on == [None, CUP, None, MILK, None]
    off = _started(f"vilingmmt={with_table}:agree=1+intent_moves=0", proposals, tasks)
    assert off == [MUG, CUP, MILK, None, None]  # asked for again: once_per_move


def test_a_checkpoint_without_a_table_decides_as_before_and_refuses_intent_moves_1(tmp_path, tasks):
    assert make_policy("vilingmmt").moves_of is not None  # the shipped pair holds a table
    assert make_policy("vilingmmt:intent_moves=0").moves_of is None
    blob = torch.load(CHECKPOINTS["vilingmmt"], weights_only=True)
    del blob["extra"]["intent_moves"]
    torch.save(blob, tmp_path / "none.pt")
    assert make_policy(f"vilingmmt={tmp_path / 'none.pt'}").moves_of is None
    with pytest.raises(UnknownPolicyError, match="holds no intent_moves table"):
        make_policy(f"vilingmmt={tmp_path / 'none.pt'}:intent_moves=1")
    for bad in ({"making tea": [["cup"]]}, {"making tea": [["teapot", "tray"]]}, ["cup"]):
        blob["extra"]["intent_moves"] = bad
        torch.save(blob, tmp_path / "bad.pt")
        with pytest.raises(UnknownPolicyError, match="intent_moves table is not"):
            make_policy(f"vilingmmt={tmp_path / 'bad.pt'}")


def test_a_request_with_slips_is_read_as_the_model_reads_its_words(with_table, tasks):
    """Speech noise in a request ("mlik", "rihgt") does not hold its move back: the sentence is
    also read word by word as the model reads it (``typo_words``); with every reader off (and
    ``requests_first``, which reads typing slips itself), not."""
    ask = "Tea. Could you put the mlik on the rihgt coutner?"
    assert _started(f"vilingmmt={with_table}:agree=1", [(MILK, ask)], tasks) == [MILK]
    off = f"vilingmmt={with_table}:agree=1+near_words=0+stem_words=0+requests_first=0"
    assert _started(off, [(MILK, ask)], tasks) == [None]


def test_read_word_by_word_no_clean_sentence_asks_for_another_move(clean_sentences):
    """Every sentence the shipped tasks, the library and the examples say, read as the model
    reads its words, asks for no move it does not ask for as said: on clean speech the rule
    decides as the sentence alone does (the held-out clean splits' figures stand)."""
    policy = make_policy("vilingmmt")
    for sentence in clean_sentences:
        as_said = parse_request(sentence, markers=False)
        read = parse_request(policy.words_read(sentence), markers=False)
        assert read in (None, as_said), sentence

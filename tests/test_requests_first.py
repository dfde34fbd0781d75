"""The learned policy's ``requests_first`` rule: an explicit request heard is the robot's next move
once it is idle, read as said, as the model reads its words, or as typed with one slip per word."""

import json

import numpy as np
import pytest

from hri_demo.model.speech import typing_slip_of, typing_slips
from hri_demo.model.suggestion import ParsedOutput
from hri_demo.model.word_neighbours import OPPOSITES
from hri_demo.policies.learned import _said_since
from hri_demo.policies.registry import make_policy
from hri_demo.policies.requests import parse_request
from hri_demo.run import main as run_main
from hri_demo.vocab.actions import Move
from hri_demo.vocab.keyboard import KEYBOARD_NEIGHBOURS

JAM, NAPKIN = Move("jam", "counter_right"), Move("napkin", "tray")


def test_typing_slips_are_a_neighbouring_key_a_letter_left_out_doubled_or_swapped():
    assert "jam" in typing_slips("iam")  # i is next to j
    assert "milk" in typing_slips("mil")  # the k left out
    assert "jam" in typing_slips("jamm")  # the m doubled
    assert "milk" in typing_slips("mlik")  # i and l swapped
    assert "right" in typing_slips("eight")  # e is next to r
    assert "still" not in typing_slips("spill")  # p and t are far apart
    assert "am" not in typing_slips("iam")  # an added letter must be a doubled one
    assert "cup" not in typing_slips("cup")
    assert all(k in KEYBOARD_NEIGHBOURS[n] for k, near in KEYBOARD_NEIGHBOURS.items() for n in near)


def test_a_typing_slip_is_read_only_when_it_has_one_meaning():
    words = {"jam", "ham", "milk", "right", "cup", "cap"}
    assert typing_slip_of("iam", words) == "jam"
    assert typing_slip_of("eight", words) == "right"
    assert typing_slip_of("cxp", words) is None  # cup or cap
    assert typing_slip_of("ja", words) is None  # shorter than three letters
    assert typing_slip_of("zebra", words) is None


def test_the_words_said_since_the_last_decision():
    assert _said_since("", "Tea.") == "Tea."
    assert _said_since("Tea.", "Tea. please put the jam on the right counter") == (
        " please put the jam on the right counter"
    )
    assert _said_since("Tea.", "Tea.") == ""
    old = "x" * 150 + " I need a plate."
    assert _said_since(old, old[60:] + " And a cup.") == " And a cup."  # the oldest fell off


@pytest.fixture(scope="module")
def policy():
    return make_policy("vilingmmt")


def test_noisy_requests_are_read_as_asked(policy):
    for sentence, move in [
        (
            "Please put the mil on the right side of the you know counter.",
            Move("milk", "counter_right"),
        ),
        ("please put the iam on the right side of ghe counter.", JAM),
        ("Please bring the cup over to the eight coujter.", Move("cup", "counter_right")),
        ("Could you put the mlik on the rihgt coutner?", Move("milk", "counter_right")),
    ]:
        assert policy.request_in(sentence) == move, sentence
    assert policy.request_in("Can I ask you to put the glass on the tray?") == Move("glass", "tray")
    assert policy.request_in("I need the mil.") is None  # no place: no request
    assert policy.request_in("Put the jam on the right counter.") is None  # no request's words


def test_no_clean_sentence_is_read_as_another_request_and_no_word_as_its_opposite(
    policy, clean_sentences
):
    """Every sentence the shipped tasks, the library and the examples say is read as the request
    it is as said (or as none): on clean speech the rule acts as the reactive baseline does."""
    for sentence in clean_sentences:
        assert policy.request_in(sentence) == parse_request(sentence), sentence
    for one, other in OPPOSITES:
        for word in one:
            assert not set(policy.typed(word).split()) & other, word


def _moves(name, steps, tasks):
    """The moves ``name`` starts at each (utterances, busy) while its model proposes the napkin."""
    policy = make_policy(name)
    policy.reset(tasks["make_toast"], np.random.default_rng(0))
    policy.describe = lambda *a: ParsedOutput("", "making toast", NAPKIN, True)
    return [policy.act({"image": None, "utterances": u, "robot_busy": b}).move for u, b in steps]


def test_a_request_heard_while_busy_is_the_next_move_once_idle(tasks):
    ask = "Toast. please put the jam on the right side of the counter"  # no full stop
    steps = [("Toast.", True), (ask, True), (ask, False), (ask, True), (ask, False), (ask, False)]
    on = _moves("vilingmmt:agree=1+intent_moves=0", steps, tasks)
    assert on == [None, None, JAM, None, NAPKIN, None]  # asked for once, then the model's own
    off = _moves("vilingmmt:agree=1+intent_moves=0+requests_first=0", steps, tasks)
    assert off == [None, None, NAPKIN, None, None, None]


@pytest.mark.parametrize("first", [1, 0])
def test_an_episode_where_the_models_own_move_used_to_win_over_a_request(tmp_path, first):
    """make_toast, test episode 11: the jam is asked for while the robot takes the knife; once
    idle, the model proposes the juice. With requests_first the robot brings the jam."""
    out = tmp_path / "ep"
    policy = f"vilingmmt:requests_first={first}"
    args = ["--task", "make_toast", "--episode", "11", "--policy", policy, "--no-video"]
    run_main([*args, "--no-baseline", "--out", str(out)])
    requests = json.loads((out / "episode.json").read_text())["requests"]
    assert requests == {"asked": 1, "fulfilled": first}

"""Intent over n-best transcripts (stargazer.cues.nbest) and where it is used."""

from __future__ import annotations

import numpy as np
import pytest

from stargazer.cues import nbest
from stargazer.cues.detect_speech import SpeechIntents
from stargazer.cues.speech import INTENTS, IntentClassifier
from stargazer.cues.state import InstructorState, Utterance


class _Lookup(IntentClassifier):
    """The real decision rule (floors) over a table of probabilities per text."""

    def __init__(self, table, **floors):
        super().__init__(np.zeros((3, 1)), np.zeros(3), INTENTS, 0.6, thresholds=floors)
        self.table, self.seen = table, []

    def probabilities_batch(self, texts):
        self.seen.append(list(texts))
        return np.array([self.table[t] for t in texts], np.float64)


TABLE = {"close up so and look": [0.7, 0.0, 0.3], "close the valve and look": [0.1, 0.0, 0.9],
         "look from the top": [0.0, 0.55, 0.45], "from the top": [0.05, 0.5, 0.45]}


def test_the_intent_is_the_weighted_mean_under_the_classifiers_floors():
    clf = _Lookup(TABLE, high=0.5)
    alone = (("close up so and look", 1.0),)
    assert nbest.intent(clf, alone) == "tight"
    # the other hypothesis of the same audio disagrees: the mean tight 0.46 is below its 0.6 floor
    spread = (("close up so and look", 0.6), ("close the valve and look", 0.4))
    assert nbest.probabilities(clf, spread) == pytest.approx([0.46, 0.0, 0.54])
    assert nbest.intent(clf, spread) == "none"
    # per-intent floors still apply: high at 0.5 answers, at its 0.6 default it abstains
    top = (("look from the top", 0.5), ("from the top", 0.5))
    assert nbest.intent(clf, top) == "high" and nbest.intent(_Lookup(TABLE), top) == "none"
    # weights are renormalised over transcripts with letters; nothing left is none
    assert nbest.probabilities(clf, (("close up so and look", 0.2), ("", 0.8))) == pytest.approx([0.7, 0.0, 0.3])
    assert nbest.intent(clf, ()) == "none" and nbest.intent(clf, (("...", 1.0),)) == "none"


def test_speech_intents_judge_an_utterance_over_its_alternatives():
    clf = _Lookup(TABLE)
    sp = SpeechIntents(classifier=clf, hold_s=0.6, speaking_s=2.0)
    u = Utterance("close up so and look", 0.0, 1.0,
                  alternatives=(("close up so and look", 0.6), ("close the valve and look", 0.4)))
    assert not sp.update(InstructorState(t=1.0, utterances=(u,)))["speech_tight"]
    assert clf.seen[-1] == ["close up so and look", "close the valve and look"]
    u1 = Utterance("close up so and look", 2.0, 3.0)   # the text alone is confident
    assert sp.update(InstructorState(t=3.0, utterances=(u1,)))["speech_tight"]


def test_the_judge_reads_only_the_heaviest_transcripts():
    clf = _Lookup(TABLE)
    alts = (("close the valve and look", 0.1), ("close up so and look", 0.5), ("look from the top", 0.1),
            ("from the top", 0.3))
    assert [t for t, _ in nbest.heaviest(alts, 2)] == ["close up so and look", "from the top"]
    # equal weights keep pocketsphinx's order; empty and weightless transcripts never count
    assert [t for t, _ in nbest.heaviest(alts + (("", 0.9), ("x y", 0.0)), 3)][2] == "close the valve and look"
    assert nbest.probabilities(clf, alts, limit=2) == pytest.approx([0.5 / 0.8 * 0.7 + 0.3 / 0.8 * 0.05, 0.3 / 0.8 * 0.5,
                                                                     0.5 / 0.8 * 0.3 + 0.3 / 0.8 * 0.45])
    assert clf.seen[-1] == ["close up so and look", "from the top"]   # one classifier pass over two texts
    many = tuple((f"close up so and look", 0.01) for _ in range(nbest.LIMIT + 5))
    nbest.intent(clf, many)
    assert len(clf.seen[-1]) == nbest.LIMIT

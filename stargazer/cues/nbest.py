"""Intent over a recogniser's n-best transcripts, not its single best guess (#11).

pocketsphinx's best transcript of garbled speech often hinges on one word ("close up so"
for "close the valve"), and the intent classifier is confident about that word.  The other
hypotheses of the same audio disagree with it when the audio was unclear.  So the intent's
probabilities are averaged over the n-best transcripts, each weighted by its share of the
n-best paths (:attr:`~stargazer.cues.state.Utterance.alternatives`, filled by
:class:`stargazer.cues.asr.Decoding` ``nbest=N``), and the classifier's own floors still
decide: below an intent's floor the answer is ``none``::

    from stargazer.cues import nbest
    alts = (("take a closer look at the", 0.6), ("a closer look at the", 0.4))
    nbest.probabilities(clf, alts)      # array([0.93, 0.01, 0.06]) over clf.classes
    nbest.intent(clf, alts)             # 'tight'
    nbest.intent(clf, ())               # 'none'

Spread-out hypotheses lower the top intent's mean probability, so doubtful audio abstains
more often: on ``speech_dev.tsv`` spoken (252 clips) wrong cues fell from 26 to 18 with the
40 best paths.  The cost is one classifier pass per distinct transcript (about 20 of them
for 40 paths: see ``stargazer bench cues --asr-nbest``).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


def probabilities(classifier, alternatives: Sequence[tuple[str, float]]) -> np.ndarray:
    """The weighted mean of ``classifier.probabilities_batch`` over the transcripts
    (weights renormalised over the non-empty ones), shape ``(len(classifier.classes),)``;
    all ``none`` when no transcript has a letter."""
    alts = [(t, float(w)) for t, w in alternatives if any(ch.isalpha() for ch in t) and w > 0]
    if not alts:
        p = np.zeros(len(classifier.classes))
        p[classifier.classes.index("none")] = 1.0
        return p
    w = np.array([x for _, x in alts])
    P = classifier.probabilities_batch([t for t, _ in alts])
    return (w / w.sum()) @ P


def intent(classifier, alternatives: Sequence[tuple[str, float]]) -> str:
    """The intent of :func:`probabilities` under the classifier's floors (``'none'`` below them)."""
    return classifier.labels_from_probabilities(probabilities(classifier, alternatives)[None])[0]

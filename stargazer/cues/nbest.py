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
    nbest.probabilities(clf, alts)      # (3,) over clf.classes, the weighted mean
    nbest.intent(clf, alts)             # 'tight', 'high' or 'none' (below the intent's floor)
    nbest.intent(clf, ())               # 'none'

Spread-out hypotheses lower the top intent's mean probability, so doubtful audio abstains
more often.  Measured with the 40 best paths (espeak-ng voices x speeds x noise, as in
``stargazer bench cues``): on ``speech_dev.tsv`` (252 clips) intent accuracy 0.766 -> 0.790
and wrong cues 26 -> 18, but on ``speech_holdout.tsv`` (180 clips) 0.783 -> 0.761 and
11 -> 14 (tight recall 0.68 -> 0.55); 10 or 20 paths, path-score weights and a weighted
vote of per-hypothesis labels did no better.  The n-best lists mostly differ in function
words, so they rarely bring back a lost command word.  On the report files, never used for a
choice (``stargazer bench cues --asr-nbest 40``, 72 clips each): ``speech_unseen.tsv``
0.847 -> 0.903, wrong cues 7 -> 1; ``speech_fresh.tsv`` 0.653 -> 0.750, wrong cues 12 -> 5.  The cost is one classifier pass per
distinct transcript (about 20 for 40 paths: 92 ms CPU p50 on an idle core, end of speech ->
cue 0.68 -> 0.75 s median; ~0.5 s CPU on a loaded 2-core machine).  Since a false zoom is
worse than a missed one and the wrong cues fell on three of the four files (56 -> 40 in all),
``stargazer listen`` judges over the 40 best by default; :class:`~stargazer.cues.asr.Decoding`
keeps ``nbest=0`` (text only) for other callers.

Only the :data:`LIMIT` (10) heaviest transcripts are judged (:func:`heaviest`): the tail of
the 40 paths is one path per text, mostly function-word variants.  Same decodings, same
classifier, the 72 clips of each report file (#11 session 7): ``speech_unseen.tsv`` intent
0.875 -> 0.889, wrong cues 3 -> 3; ``speech_fresh.tsv`` 0.764 -> 0.764, wrong cues 5 -> 4;
transcripts per clip 25 -> 10, but the judge's CPU only 530 -> 405 ms p50 per utterance
(40 utterances of ``speech_unseen.tsv``, load average ~16 on 2 cores: a batch's fixed cost
dominates).  Judging 5 or 20 instead:
unseen 0.889 / 0.861, fresh 0.806 / 0.764 (wrong cues 4 / 4 and 3 / 5).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np


#: pocketsphinx's best paths decoded per utterance where the n-best judge is on by default
#: (``stargazer listen --nbest``, ``stargazer bench cues --asr-nbest``)
PATHS = 40
#: the intent is judged over at most this many transcripts, the heaviest (see the module docstring)
LIMIT = 10


def heaviest(alternatives: Sequence[tuple[str, float]], limit: int = LIMIT) -> list[tuple[str, float]]:
    """The ``limit`` heaviest transcripts that have a letter and a positive weight (on equal
    weights the earlier one first, as pocketsphinx ranked them), heaviest first."""
    alts = [(t, float(w)) for t, w in alternatives if any(ch.isalpha() for ch in t) and w > 0]
    order = sorted(range(len(alts)), key=lambda i: (-alts[i][1], i))
    return [alts[i] for i in order[:max(1, limit)]]


def probabilities(classifier, alternatives: Sequence[tuple[str, float]], limit: int = LIMIT) -> np.ndarray:
    """The weighted mean of ``classifier.probabilities_batch`` over the ``limit`` heaviest
    transcripts (:func:`heaviest`; weights renormalised over them), shape
    ``(len(classifier.classes),)``; all ``none`` when no transcript has a letter."""
    alts = heaviest(alternatives, limit)
    if not alts:
        p = np.zeros(len(classifier.classes))
        p[classifier.classes.index("none")] = 1.0
        return p
    w = np.array([x for _, x in alts])
    P = classifier.probabilities_batch([t for t, _ in alts])
    return (w / w.sum()) @ P


def intent(classifier, alternatives: Sequence[tuple[str, float]], limit: int = LIMIT) -> str:
    """The intent of :func:`probabilities` under the classifier's floors (``'none'`` below them)."""
    return classifier.labels_from_probabilities(probabilities(classifier, alternatives, limit)[None])[0]

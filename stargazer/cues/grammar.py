"""Command phrases spotted beside the language model (pocketsphinx keyphrase search).

The n-gram LM often garbles the very words that carry a request ("look from the top" heard as
"so").  So each speech segment is decoded twice: once by the LM, and once by a keyphrase
search (``kws``) that listens only for the command phrases below, each against pocketsphinx's
phone loop (the garbage model) with its own detection threshold.  A phrase spotted there
*replaces* the LM words it overlaps in time, and the intent classifier then judges the merged
transcript as usual, so a spotted "close up" inside "close up the box" still comes out as
``none``::

    from stargazer.cues import grammar
    grammar.COMMANDS[0]                        # Command('tight', 'closer look', 1e-30)
    grammar.keyphrase_list()                   # 'closer look /1e-30/\\n...' (pocketsphinx kws format)
    grammar.merge([Word("you", 0, 20), Word("so", 21, 60)], [Word("from the top", 25, 70)])
    # 'you from the top'

How they were chosen.  47 candidate phrases came from the training sentences' paraphrase
families (``speech_train.tsv``).  Each was spotted at thresholds 1e-10, 1e-20, 1e-30 and
1e-40 in ``speech_holdout.tsv`` spoken by the three espeak-ng voices at 140-200 wpm, clean
and in workshop noise (:mod:`stargazer.cues.spoken`; 180 clips).  A phrase is kept at the
most lenient threshold where it was spotted at least twice in sentences of its own intent
and at least 8 times as often there as in all other sentences; the rest are dropped.
Short phrases (``above``, ``up top``, ``zoom in``, ``high up``) fire on almost any speech at
every threshold and did not survive.  A false zoom is worse than a missed one: the rule errs
towards silence.  ``speech_dev.tsv`` and ``speech_unseen.tsv`` were not used for the choice.

Weighed with the n-best judge instead (#11 session 8, not kept): the merged transcript added to
a segment's n-best at a share of 0.1-0.5 (the LM's shares scaled down to make room), 10-best
judge, lw 4.5, 72 clips per file.  Share 0.2, the best on the choice files: ``speech_dev``
0.778 -> 0.778 (wrong cues 5 -> 5), ``speech_holdout`` 0.792 -> 0.847 (3 -> 3); on the report
files ``speech_unseen`` 0.875 -> 0.861 (4 -> 5), ``speech_fresh`` 0.792 -> 0.806 (3 -> 3),
``speech_blind`` 0.806 -> 0.819 (7 -> 7), for one more keyphrase pass per segment (~25 % of the
LM pass's CPU).  The spotted phrase alone instead of the merged text did no better.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence


@dataclass(frozen=True)
class Command:
    intent: str        # "tight" or "high"
    phrase: str        # lower-case words, each in the recogniser's dictionary
    threshold: float   # kws detection threshold (smaller = spotted more easily)


@dataclass(frozen=True)
class Word:
    """A recognised word or phrase with its first and last 10 ms frame (inclusive)."""

    text: str
    start: int
    end: int


#: the spotted command phrases (see the module docstring for how they were chosen)
COMMANDS: tuple[Command, ...] = (
    Command("tight", "closer look", 1e-30),
    Command("tight", "close look", 1e-20),
    Command("tight", "up close", 1e-10),
    Command("tight", "look closer", 1e-20),
    Command("tight", "get closer", 1e-30),
    Command("tight", "come closer", 1e-30),
    Command("tight", "get in close", 1e-40),
    Command("tight", "in close", 1e-20),
    Command("tight", "closely", 1e-20),
    Command("tight", "tight shot", 1e-20),
    Command("tight", "close view", 1e-20),
    Command("tight", "closer view", 1e-30),
    Command("tight", "detail", 1e-20),
    Command("tight", "carefully", 1e-20),
    Command("high", "from the top", 1e-30),
    Command("high", "from up high", 1e-30),
    Command("high", "overhead", 1e-10),
    Command("high", "straight down", 1e-30),
    Command("high", "from overhead", 1e-40),
    Command("high", "look down on", 1e-30),
)


def keyphrase_list(commands: Sequence[Command] = COMMANDS) -> str:
    """The phrases in pocketsphinx's keyphrase-file format, one ``phrase /threshold/`` a line."""
    return "".join(f"{c.phrase} /{c.threshold:.0e}/\n" for c in commands)


def merge(words: Sequence[Word], spots: Sequence[Word]) -> str:
    """The LM's words with each spotted phrase in place of the words it overlaps (a word
    overlaps when its middle frame lies inside the phrase); a phrase the LM already heard
    there is kept once."""
    out = [w for w in words if w.text]
    for s in spots:
        out = [w for w in out if not s.start <= (w.start + w.end) / 2 <= s.end]
        out.append(s)
    out.sort(key=lambda w: (w.start, w.end))
    return " ".join(w.text for w in out)

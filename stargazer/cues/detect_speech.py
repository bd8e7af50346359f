"""Speech intents: each finished utterance -> tight / high / normal, held as a short event.

The intent comes from the utterance itself when an upstream recogniser already labelled it
(the prototype's ``{"shotType": ...}`` packets), else from
:class:`~stargazer.cues.speech.IntentClassifier` on its text, or over its n-best
transcripts when the recogniser kept them (:mod:`stargazer.cues.nbest`)::

    sp = SpeechIntents(classifier=None, hold_s=0.6, speaking_s=2.0)   # loads the default model lazily
    sp.update(state)   # {'speech_tight': True, 'speech_high': False, 'speech_normal': False, 'speaking': True}
    sp.last            # (text, intent) of the latest utterance
"""

from __future__ import annotations

import math

from .filters import MinOn
from .state import InstructorState

#: labels other sources use for the same intents (the prototype's shotType values)
ALIASES = {"tight": "tight", "close-up": "tight", "closeup": "tight", "close_up": "tight", "zoom": "tight",
           "high": "high", "overhead": "high", "top": "high", "high-angle": "high",
           "normal": "normal", "reset": "normal", "none": "none", "": "none"}
MAX_TEXT = 500


class SpeechIntents:
    def __init__(self, classifier, hold_s: float, speaking_s: float):
        self.classifier = classifier
        self.hold_s, self.speaking_s = hold_s, speaking_s
        self.pulses = {k: MinOn(0.0) for k in ("tight", "high", "normal")}
        self.last_end = -math.inf
        self.last: tuple[str, str] | None = None
        self.errors = 0

    def _model(self):
        if self.classifier is None:  # a missing model is an installation error: let it raise
            from .speech import IntentClassifier

            self.classifier = IntentClassifier.load_default()
        return self.classifier

    def intent_of(self, utt) -> str:
        if utt.intent is not None:
            return ALIASES.get(str(utt.intent).strip().lower(), "none")
        text = utt.text if isinstance(utt.text, str) else ""
        text = text.strip()[:MAX_TEXT]
        if not text:
            return "none"
        model = self._model()
        try:
            if utt.alternatives:
                from . import nbest

                return ALIASES.get(nbest.intent(model, [(t[:MAX_TEXT], w) for t, w in utt.alternatives]), "none")
            return ALIASES.get(model.classify(text), "none")
        except Exception:  # a model failure must not take the session down; it is counted
            self.errors += 1
            return "none"

    def update(self, state: InstructorState) -> dict[str, bool]:
        t = state.t
        for u in state.utterances:
            intent = self.intent_of(u)
            self.last = (u.text, intent)
            if isinstance(u.end, (int, float)) and math.isfinite(u.end):
                self.last_end = max(self.last_end, min(float(u.end), t))
            if intent in self.pulses:
                self.pulses[intent].trigger(t, self.hold_s)
        out = {f"speech_{k}": p.update(t, False) for k, p in self.pulses.items()}
        out["speaking"] = t - self.last_end <= self.speaking_s
        return out

"""Shipped cue-model files (weights, data); a package only so the wheel includes them."""

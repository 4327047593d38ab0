"""The example clips, with the arms, glTF and mocap files they read: package data of
``inbetween.examples`` (pyproject's package-dir maps this folder there), found in any install
with ``importlib.resources.files("inbetween.examples")``."""

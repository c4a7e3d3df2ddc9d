"""``python -m towline ...`` runs the same command as ``towline ...``."""

from towline.cli import run

run()

import os

# No network, no writes into the user's home: Rerun analytics off, matplotlib headless.
os.environ.setdefault("RERUN_ANALYTICS", "0")
os.environ.setdefault("MPLBACKEND", "Agg")

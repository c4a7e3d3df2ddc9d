import os

# No network, no writes into the user's home: Rerun 0.41's binaries keep analytics off when CI
# is set (RERUN_ANALYTICS is kept for older/newer releases), matplotlib headless.
os.environ.setdefault("CI", "1")
os.environ.setdefault("RERUN_ANALYTICS", "0")
os.environ.setdefault("MPLBACKEND", "Agg")

import os

# No network, no writes into the user's home: Rerun 0.41's binaries keep analytics off when CI
# is set (RERUN_ANALYTICS is kept for older/newer releases), matplotlib headless.
os.environ.setdefault("CI", "1")
os.environ.setdefault("RERUN_ANALYTICS", "0")
os.environ.setdefault("MPLBACKEND", "Agg")

import pytest


@pytest.fixture
def in_tmp(tmp_path, monkeypatch):
    """Run the test in its tmp_path: runs without --out write their logs to ./runs, kept out of
    the checkout.  A module uses it for all its tests with
    ``pytestmark = pytest.mark.usefixtures("in_tmp")``."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def scenario_file(tmp_path):
    """write(text, name='small.toml') -> the path of a scenario file with that text in
    tmp_path."""
    def write(text: str, name: str = "small.toml"):
        p = tmp_path / name
        p.write_text(text)
        return p

    return write

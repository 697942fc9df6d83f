"""Where the tests find the DimRad binaries and the repository."""

import os
import pathlib

import pytest

REPOSITORY = pathlib.Path(__file__).resolve().parents[3]


@pytest.fixture(scope="session")
def dimrad_bin() -> pathlib.Path:
    """The directory of the `dimrad` binaries: `DIMRAD_BIN`, else the
    repository's debug build."""
    directory = pathlib.Path(os.environ.get("DIMRAD_BIN", REPOSITORY / "target" / "debug"))
    if not (directory / "dimrad").is_file():
        pytest.fail(
            f"no dimrad binary in {directory}: build the workspace (cargo build --bins) "
            "or set DIMRAD_BIN"
        )
    return directory


@pytest.fixture(scope="session")
def iceoryx2_config() -> str:
    """The repository's iceoryx2 settings, which the system runs with."""
    return str(REPOSITORY / "config" / "iceoryx2.toml")

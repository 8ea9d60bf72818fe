"""Shared fixtures: small scenes that every test module can build on."""

import pytest

from granpipe.scene import Scene


@pytest.fixture(scope="session", autouse=True)
def slurm_client_answers_at_once(tmp_path_factory):
    """Every Snakemake start loads the SLURM executor plugin, which runs
    `scontrol show config`; where a SLURM client is installed and no
    controller answers (a CI machine after .ci/slurm/test.sh), that waits
    10 s, for each of the tests' ~100 Snakemake runs. The tests run
    Snakemake locally only, so scontrol reads an empty config and fails at
    once (the plugin then assumes its defaults)."""
    empty = tmp_path_factory.mktemp("slurm") / "slurm.conf"
    empty.touch()
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("SLURM_CONF", str(empty))
        yield


@pytest.fixture
def paper_scene():
    """The paper's point N=5, phi=0.5, f=50 Hz, Gamma=20, over a few periods."""
    return Scene.from_dict({"integration": {"periods": 4}})

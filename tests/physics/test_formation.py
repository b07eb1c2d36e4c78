
import numpy as np
import pytest

from tether_gym.physics import eom
from tether_gym.physics.formation import Formation


@pytest.mark.parametrize("n_sub", [1, 2, 3, 4])
def test_mass_ratios_and_initial_state(n_sub):
    f = Formation(500.0, [100.0 * (i + 1) for i in range(n_sub)])
    total = 500.0 + sum(100.0 * (i + 1) for i in range(n_sub))
    np.testing.assert_allclose(f.mass_ratios, [100.0 * (i + 1) / total for i in range(n_sub)])
    assert f.parent_ratio + f.mass_ratios.sum() == pytest.approx(1.0)
    theta = np.linspace(0, 2 * np.pi, n_sub, endpoint=False)
    y = f.initial_state([0.1, 0, 0.2, 0, 1.0, 0], theta, np.pi / 2, 10.0, 0.0)
    assert y.shape == (6 + 6 * n_sub,)
    q, qd = eom.unpack_state(y)
    np.testing.assert_allclose(np.cos(q[3:3 + n_sub] - theta), 1.0)
    np.testing.assert_allclose(qd[3:3 + n_sub], 10.0)


@pytest.mark.parametrize(
    "parent, subs, match",
    [(0.0, [1.0], "parent_mass_kg"), (-1.0, [1.0], "parent_mass_kg"), (1.0, [], "N = 0"),
     (1.0, [1.0, 0.0], "sub_masses_kg"), (1.0, [np.nan], "sub_masses_kg")],
)
def test_bad_masses(parent, subs, match):
    with pytest.raises(ValueError, match=match):
        Formation(parent, subs)


@pytest.mark.slow
def test_importing_the_physics_imports_no_env_stack():
    """``import tether_gym.physics.eom`` (and with it the package) loads neither Gymnasium nor
    any learning or rendering library (the import-linter contracts in pyproject.toml check
    the modules' own imports; this checks what an import actually loads)."""
    import subprocess
    import sys

    code = ("import sys, tether_gym.physics.eom, tether_gym.physics.halo, "
            "tether_gym.physics.integrate; "
            "print(sorted(m for m in ('gymnasium', 'torch', 'rerun', 'stable_baselines3', "
            "'matplotlib') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    assert out.strip() == "[]"


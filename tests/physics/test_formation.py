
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


def test_physics_core_imports_no_env_stack():
    """The layering rule (as import-linter would check it): no module of tether_gym.physics
    imports gymnasium, torch, rerun, SB3 or any other part of tether_gym.

    (``import tether_gym`` itself registers the environments and so imports gymnasium; the
    rule is about the physics modules' own dependencies.)
    """
    import ast
    from pathlib import Path

    import tether_gym.physics as phys

    forbidden = {"gymnasium", "torch", "rerun", "stable_baselines3", "yaml"}
    for path in Path(phys.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = [node.module or ""] if node.level == 0 else []
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                assert top not in forbidden, (path.name, name)
                assert not name.startswith("tether_gym.") or name.startswith(
                    "tether_gym.physics"), (path.name, name)

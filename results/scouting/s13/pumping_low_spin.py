"""Issue 14: the pumping gain on the southern Genesis halo at 6-10 n, core
(``pumping.measure_gain_action``) over prediction, for one- and two-period windows starting
at apogee (phase 0.5) and at perigee (0.0), and its linearity in e.  The numbers are in
docs/physics.md.  Run from the repository root: python results/scouting/s13/pumping_low_spin.py
"""

from tether_gym.physics import halo, pumping

orbit = halo.paper_orbit("genesis_south")
for omega in (6.0, 8.0, 10.0):
    for periods in (1.0, 2.0):
        for phase in (0.5, 0.0):
            m = pumping.measure_gain_action(omega, orbit, periods=periods, start_phase=phase)
            print(f"Omega {omega:4.1f} periods {periods} start {phase}: core {m.measured:.4f}, "
                  f"prediction {m.pendulum:.4f}, ratio {m.measured / m.pendulum:.4f}", flush=True)
for omega in (6.0, 10.0):
    for depth in (1e-5, 1e-6):
        for periods in (1.0, 2.0):
            m = pumping.measure_gain_action(omega, orbit, periods=periods, depth=depth)
            print(f"Omega {omega:4.1f} e {depth:g} periods {periods}: ratio "
                  f"{m.measured / m.pendulum:.4f}", flush=True)

"""The contact stiffness each plant gives its surfaces at the peak of a strike (N/mm).

MuJoCo takes ``solref``/``solimp``, not a force law, so the stiffness they give depends on the
effective mass in touch and is measured: the strongest contact force of each run divided by
MuJoCo's penetration at that sub-step, for the subject's forearm and for a fixed stiff surface
(MuJoCo's defaults), on the planar arm and the Panda (:mod:`wbc.scenarios.surface_stiffness`).
For the Pinocchio plant it follows from the Hunt–Crossley law at the no-reaction peak force.

    PYTHONPATH=. python examples/mujoco_contact_stiffness.py
"""

from __future__ import annotations

from wbc.scenarios.surface_stiffness import main

if __name__ == "__main__":
    main()

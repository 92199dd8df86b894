"""Time histories that every solver fills, step by step, for the results."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contact import contact_force
from ..system import System


@dataclass(eq=False)
class History:
    """Per-step outputs. Heights in m (z up), forces in N."""

    contact_force: np.ndarray  # (n_steps, n_contacts)
    head_height: np.ndarray  # (n_steps, n_contacts)
    wire_height: np.ndarray  # (n_steps, n_contacts) contact surface at the contact point
    force_wire_height: np.ndarray  # (n_steps, n_forces) wire under each moving force
    probe_displacement: np.ndarray  # (n_steps, n_probes) dynamic displacement u at probes
    support_uplift_max: np.ndarray  # (n_supports,) max over time of u at each support
    info: dict = field(default_factory=dict)  # solver facts for the summary's "run" section

    @classmethod
    def allocate(cls, system: System) -> History:
        n, n_c, n_f = system.n_steps, system.contacts.count, system.forces.count
        return cls(
            contact_force=np.zeros((n, n_c)),
            head_height=np.zeros((n, n_c)),
            wire_height=np.zeros((n, n_c)),
            force_wire_height=np.zeros((n, n_f)),
            probe_displacement=np.zeros((n, len(system.probe_x))),
            support_uplift_max=np.where(system.catenary.support_dofs >= 0, -np.inf, 0.0),
        )

    def record(self, step: int, u: np.ndarray, gap: np.ndarray, system: System) -> None:
        """Store step ``step`` from the full displacement vector ``u`` and the contact gaps."""
        forces = system.forces
        self.head_height[step] = u[system.heads]
        self.wire_height[step] = u[system.heads] - gap
        self.contact_force[step] = contact_force(gap, system.contact_stiffness)
        if forces.count:
            self.force_wire_height[step] = (forces.weights[step] * u[forces.dofs[step]]).sum(-1) + \
                system.force_surface[step]
        if len(system.probe_x):
            self.probe_displacement[step] = (system.probe_weights * u[system.probe_dofs]).sum(-1)
        if step % system.support_every:
            return
        supports = system.catenary.support_dofs  # held supports (−1) stay at their initial 0
        free = supports >= 0
        self.support_uplift_max[free] = np.maximum(self.support_uplift_max[free], u[supports[free]])

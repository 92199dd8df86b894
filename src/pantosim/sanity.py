"""Numerical sanity of a case before it runs: warn with the numbers, or refuse where the result
would be meaningless.

Frequencies that the time step must resolve: the highest catenary mode kept (the modal
solver's cut-off) and each pantograph's contact frequency √(k_c/m_head), the head bouncing on
the contact spring. Newmark's average-acceleration rule is stable at any step, but it
lengthens a period T by about (π·dt/T)²/3: 20 steps per period keep that under 1 %, and under
2 steps per period the frequency is not represented at all. An under-resolved contact
frequency is refused (every run with contact excites it); an under-resolved cut-off is warned
about (a slow run need not excite its highest modes).
"""

from __future__ import annotations

import math

STEPS_WARN = 20  # steps per period below which the period error exceeds about 1 %
STEPS_REFUSE = 2  # steps per period below which the frequency is not represented
MAX_UPLIFT = 1e4  # N: ten times the largest static uplift of any pantograph in service
WINDOW_CYCLES = 10  # filter periods the analysis window should hold at the least


def sanity(case, solver: str | None = None) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """(refusals, warnings) of running ``case`` with ``solver``: lists of (key, reason)."""
    from .estimate import chosen_solver

    solver = chosen_solver(case, solver)
    run = case.run
    refuse, warn = [], []

    def resolve(frequency: float, key: str, what: str, *, may_refuse: bool) -> None:
        steps = 1.0 / (frequency * run.dt)
        text = (f"dt = {run.dt:g} s gives {steps:.3g} steps per period of {what} at {frequency:.4g} Hz; "
                f"choose dt ≤ {1.0 / (STEPS_WARN * frequency):.2g} s")
        if steps < STEPS_REFUSE and may_refuse:
            refuse.append((key, text + " (under 2 steps per period the result is meaningless)"))
        elif steps < STEPS_WARN:
            warn.append((key, text + f" for a period error under 1 % ({STEPS_WARN} steps)"))

    if solver == "modal":
        # a warning only: a slow or quasi-static run need not excite its highest modes
        resolve(run.mode_cutoff_hz, "run.dt", "the highest mode kept (run.mode_cutoff_hz)", may_refuse=False)
    heads = {p.name: math.sqrt(case.contact.stiffness / p.masses[0]) / (2 * math.pi)
             for p in case.pantographs if p.model == "lumped"}
    if heads:
        name = max(heads, key=heads.get)  # the head with the highest contact frequency
        contact_hz = heads[name]
        # the contact oscillation is excited in every run with contact: refused when not resolved
        resolve(contact_hz, "run.dt", f"pantograph {name!r}'s head on the contact spring", may_refuse=True)
        if solver == "modal" and contact_hz > run.mode_cutoff_hz:
            refuse.append(("run.mode_cutoff_hz",
                           f"the contact frequency of pantograph {name!r}, √(contact.stiffness/m_head) = "
                           f"{contact_hz:.4g} Hz, lies above the mode cut-off {run.mode_cutoff_hz:g} Hz, so the "
                           f"modal solver cannot follow the contact; raise run.mode_cutoff_hz above "
                           f"{contact_hz:.3g} Hz or use run.solver = \"direct\""))

    fastest = run.speed_kmh if run.speed_profile is None else max(v for _, v in run.speed_profile)
    for panto in case.pantographs:
        uplift = panto.uplift.force(fastest)
        if uplift > MAX_UPLIFT:
            refuse.append((f"pantographs.{panto.name}.uplift", f"the uplift reaches {uplift:.3g} N at "
                                                              f"{fastest:g} km/h, beyond any pantograph "
                                                              f"({MAX_UPLIFT:g} N)"))

    x0, x1 = case.window
    duration = (x1 - x0) / (fastest / 3.6)
    if duration * run.filter_hz < WINDOW_CYCLES:
        warn.append(("run.skip_spans", f"the analysis window lasts {duration:.3g} s, under {WINDOW_CYCLES} periods of "
                                       f"the {run.filter_hz:g} Hz filter; its statistics are not representative"))
    return refuse, warn

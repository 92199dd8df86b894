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

import itertools
import math

from .span import WAVE_SPEED_SHARE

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
    for panto in case.pantographs:  # driven inputs: what the car body does must be resolved as well
        motion, key = panto.base_motion, f"pantographs.{panto.name}.base_motion"
        if motion is not None and motion.frequency_hz is not None:
            resolve(motion.frequency_hz, f"{key}.frequency_hz", f"pantograph {panto.name!r}'s base motion",
                    may_refuse=True)
        elif motion is not None:
            spacing = min(b[0] - a[0] for a, b in itertools.pairwise(motion.table))
            if spacing < 2 * run.dt:
                warn.append((f"{key}.table", f"rows {spacing:g} s apart are closer than two steps "
                                             f"(dt = {run.dt:g} s): the steps sample the table too coarsely"))
    for key, wear in _wears(case.catenary):  # the wear's passing frequency v/λ along the surface
        resolve((fastest / 3.6) / wear.wavelength, f"catenary.{key}wear.wavelength",
                f"the wear passing at {fastest:g} km/h", may_refuse=True)
    refuse += _wave_speed_problems(case.catenary, fastest, warn)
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


def _wave_speed_problems(catenary, speed_kmh: float, warn: list) -> list[tuple[str, str]]:
    """A catenary of wires run near or above its contact wire's wave speed √(T/ρA): warned
    beyond 70 % of it (EN 50119), refused at or above it, where a moving load on a taut
    string resonates and the linear model's response means nothing."""
    wires = catenary.flexible if catenary.type == "portal" else catenary if catenary.type == "flexible" else None
    if wires is None:
        return []
    key = "catenary.flexible.contact_wire.tension" if catenary.type == "portal" else "catenary.contact_wire.tension"
    c_kmh = 3.6 * wires.contact_wire.wave_speed
    text = (f"the train reaches {speed_kmh:g} km/h, {100 * speed_kmh / c_kmh:.0f} % of the contact wire's wave "
            f"speed √(T/ρA) = {c_kmh:.1f} km/h")
    if speed_kmh >= c_kmh:
        return [(key, text + "; at or above it the wire cannot carry the pantograph's wave ahead of it and the "
                      "result is meaningless: raise the tension or lower the speed")]
    if speed_kmh > WAVE_SPEED_SHARE * c_kmh:
        warn.append((key, text + f", above the {100 * WAVE_SPEED_SHARE:g} % that EN 50119 allows for operation"))
    return []


def _wears(catenary):
    """(key prefix below catenary, Wear) of every wear the catenary has: its own, and each
    section's (a section's own wear key, or the line's)."""
    found = [("", catenary.wear)] if getattr(catenary, "wear", None) is not None else []
    for k, section in enumerate(getattr(catenary, "sections", None) or []):
        if section.wear is not None:
            found.append((f"sections[{k}].", section.wear))
    return found

"""Catenary types. Each module builds, from its case section, a model that offers the
solvers the same interface: sparse ``mass``/``stiffness``/``damping`` on its dynamic DOFs,
``locate(x)``, ``element_of(x)`` and ``element_dofs`` for the contact geometry,
``surface_height(x)`` and ``support_x``/``support_dofs``. Modes are cached by the matrices
themselves (``cache.fingerprint``), so a model needs no key of its own.
A new catenary type is a new module registered here.
"""

from __future__ import annotations

from . import rigid

BUILDERS = {"rigid": rigid.build}


def build_catenary(params):
    """Build the model of the case's ``[catenary]`` section."""
    return BUILDERS[params.type](params)

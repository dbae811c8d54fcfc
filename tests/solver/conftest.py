"""Fixtures shared by the solver tests: the paper's room reference, per calculation point."""

from __future__ import annotations

import pytest

from reference_solutions.paper_room import room_reference as converged_room


@pytest.fixture(scope="module")
def room_reference():
    """ref(rho) -> (the converged radiosity at each of the 40 x 40 floor-grid cell centres, lx;
    its floor mean, lx): `reference_solutions.paper_room`."""

    def ref(rho):
        r = converged_room(rho)
        return r.centre_grid, r.floor_mean

    return ref

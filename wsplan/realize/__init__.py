"""Realizing intermediate states as a valid path (paper Sections 4-5): coordination, collision-triggered
subdivision, and the local bridge and joint-space shortcuts wsplan adds."""

"""Intermediate states (paper Section 4, Algorithm 1): FindNextState, the trail-following legs, the
turn in place and the self-collision repairs."""

"""The pure game core: kinematics (Eqs. 1-3), partition (Lemmas 1-3, Theorem 1), value, simulator."""

"""The QP backends, one class per solver (names as qpsolvers spells them)."""

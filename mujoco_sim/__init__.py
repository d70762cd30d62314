"""MuJoCo cross-check of the analytic model (issue 3): not built yet.

This package will rebuild each case in MuJoCo (>= 4.0) with 1D flex rod links and a
slider base, driven by the same feedback-linearization controller.
"""

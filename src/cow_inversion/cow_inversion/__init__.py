"""DFS feasible paths and sparse path-flow inversion (Eq 13-16), Appendix B ensemble and the inversion node."""

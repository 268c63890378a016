"""0D heart-pulmonary closed loop (Eq 3-4, Appendix A) and the heart node."""

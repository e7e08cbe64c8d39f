"""Analysis layer: report figures, the claims of the paper and the reproduction report."""

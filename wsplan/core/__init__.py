"""The stage-independent core of wsplan: the planning budget, compiled-kernel warm-up, the key-point
tree, the judge's motion check and the polyline helpers."""

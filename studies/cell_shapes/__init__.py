"""Study cell_shapes (see cell_shapes.py)."""

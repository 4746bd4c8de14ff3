"""Study figS1_corner_spot (see figS1_corner_spot.py)."""

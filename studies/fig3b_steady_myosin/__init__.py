"""Study fig3b_steady_myosin (see fig3b_steady_myosin.py)."""

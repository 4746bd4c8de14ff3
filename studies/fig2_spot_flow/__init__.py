"""Study fig2_spot_flow (see fig2_spot_flow.py)."""

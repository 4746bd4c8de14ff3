"""Study figS2_lambda_sweep (see figS2_lambda_sweep.py)."""

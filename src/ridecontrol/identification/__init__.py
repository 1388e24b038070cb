"""Identification: fit model parameters to measured records with the exact RK4 sensitivities."""

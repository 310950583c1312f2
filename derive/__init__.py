"""Derivation of the models from their energies (SymPy, derivation time only): `python -m derive`."""

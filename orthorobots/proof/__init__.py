"""Proofs by outward-rounded interval arithmetic that a square is regular or lies in the RDW, and the certificates of an
analysis built from them."""

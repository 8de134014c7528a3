"""The one calculation service: what the calculators and the dimensioning jobs both compute
through (:mod:`gripdb.calculation.model`), the calculators' table look-ups and requests, and the
handling loads."""

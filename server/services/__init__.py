"""Use cases: validate, check against the machine, store, audit. No HTTP here."""

"""Repositories: the only code that speaks SQL. Functions take a Session and plain values."""

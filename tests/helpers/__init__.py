"""Helpers shared by the tests (not collected: no ``test_`` modules here)."""

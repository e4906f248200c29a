"""Machinery shared by D-A3C and A3C."""

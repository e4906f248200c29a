"""hwround."""

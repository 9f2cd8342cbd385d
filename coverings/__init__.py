"""coverings."""

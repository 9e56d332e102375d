"""See DESIGN.md; filled in by its own issue."""

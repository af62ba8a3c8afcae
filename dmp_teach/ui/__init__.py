"""The operator TUI (Textual). Nothing in the core depends on this package."""

"""The report's rendering: figures, text and the HTML / Markdown page."""

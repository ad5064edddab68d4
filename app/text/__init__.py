"""The text panels: status, headline, metrics and equations, notices, and how numbers read."""

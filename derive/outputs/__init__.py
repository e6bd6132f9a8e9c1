"""What a user reads: the terminal summary, figures (their data twins in figures, drawn by plots in the
painter's process), reports from the templates, notebooks, and derive's own notation and escaping.
"""

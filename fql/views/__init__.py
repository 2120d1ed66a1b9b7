"""Views: matplotlib figures and rerun recordings of what the studies computed. Plots never
train."""

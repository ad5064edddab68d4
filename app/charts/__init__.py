"""The plot panel's charts: their styles, the plots, their options, the phase plane, the zoom."""

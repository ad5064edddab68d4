"""The control panel: the run's settings, the gains' sliders, the Run buttons and the presets."""

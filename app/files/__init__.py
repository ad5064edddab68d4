"""What goes in and out as files: downloads, Record, exports, settings files, recordings."""

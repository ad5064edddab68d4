"""The background searches: the gain landscape, the Tune tab and the jobs they run in."""

"""The guided lessons: the Lessons tab, the lesson files (the *.toml here) and their claims."""

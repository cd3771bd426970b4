"""Takes: recording them, replaying them, overdubbing them and fitting them into scripts."""

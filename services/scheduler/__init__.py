"""The scheduler service (``cadforge scheduler``)."""

"""The REST API and the live dashboard (``cadforge api``)."""

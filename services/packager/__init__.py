"""The packager service (``cadforge packager``)."""

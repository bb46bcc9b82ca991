"""The distributed generation service: scheduler, Celery workers, packager and REST API.

Every service runs the library pipeline of ``cadforge generate`` (planner, sandboxed
``execute_candidate``, atomic ``commit_sample``, ``package_release``); state lives in
PostgreSQL (Alembic migrations in ``migrations/``), tasks travel over Redis as Celery messages
carrying attempt ids only.
"""

"""Shared pieces of the services: settings, the PostgreSQL schema and its operations, storage."""

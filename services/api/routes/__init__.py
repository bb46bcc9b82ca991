"""The API's routers, one module per resource (included by :func:`services.api.app.create_app`)."""

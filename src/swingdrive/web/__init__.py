"""The local web app (``swingdrive serve``): FastAPI JSON endpoints and one static page.

Presentation only: the server calls the library and serialises its results; the page draws them.
See :mod:`swingdrive.web.app` and ``docs/webapp.md``.
"""


def create_app(*args, **kwargs):
    """See :func:`swingdrive.web.app.create_app` (imported lazily: FastAPI is an optional dependency)."""
    from swingdrive.web.app import create_app as _create

    return _create(*args, **kwargs)


__all__ = ["create_app"]

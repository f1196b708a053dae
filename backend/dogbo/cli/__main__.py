"""``python -m dogbo.cli``: the ``dogbo`` command."""

from dogbo.cli.main import app

# Guarded: a worker process spawned by the service (multiprocessing's spawn, Dask's nanny) imports this module
# again as ``__mp_main__``, and must not run the command line there.
if __name__ == "__main__":
    app()

"""The files of a study: ``<stem>.json``, ``.md`` and ``.png``, written by rank 0."""

import json
import os


def write_files(document, directory, comm, stem, to_markdown, plot, what):
    """``<stem>.json``, ``.md`` (``to_markdown``) and ``.png`` (``plot``) on rank 0; errors raised
    on every rank."""
    paths = [os.path.join(directory, f"{stem}.{suffix}") for suffix in ("json", "md", "png")]
    error = None
    if comm.Get_rank() == 0:
        try:
            os.makedirs(directory, exist_ok=True)
            with open(paths[0], "w") as stream:
                json.dump(document, stream, indent=1)
            with open(paths[1], "w") as stream:
                stream.write(to_markdown(document))
            plot(document, paths[2])
        except OSError as failure:
            error = str(failure)
    error = comm.bcast(error, root=0)
    if error:
        from ..io import OutputError

        raise OutputError(f"cannot write the {what} to {directory!r}: {error}")
    return paths

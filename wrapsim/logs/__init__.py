"""MCAP logs of wrapping episodes: schemas, writer, reader and validator."""

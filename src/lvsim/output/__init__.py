"""What a run produces: the :class:`~lvsim.output.results.Result`, figures, the
HTML/PDF reports and the output-file policy (:mod:`lvsim.output.files`)."""

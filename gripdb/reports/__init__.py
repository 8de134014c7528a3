"""The pictures: the part preview (:mod:`.preview`), the job report figure (:mod:`.figure`) and the
cup layout for CAD (:mod:`.layout`), drawn with one colour table (:mod:`.colours`).

This package sits outside the numeric core on purpose: the core (``gripdb.core``) computes and is
imported by Dask workers and the CLI, which never draw; the pictures read the core's results
(surface-class codes, exclusion codes, grids) and turn them into colours, so they depend on the core
and never the other way round. Keeping the preview here too is what lets one colour table serve
every picture without the core importing anything of presentation.
"""

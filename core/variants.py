"""The build variants whose instances draw at random (positions and control points from the
instance parameter ``seed``, as Pub1's code did): on them a method's seed is not the seed of
the instance. Importing nothing, so that the catalog and the command line's parser stay light."""

SAMPLED_VARIANTS = ("pub1",)

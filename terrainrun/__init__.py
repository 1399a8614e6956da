"""terrainrun: a MuJoCo zebra-tailed lizard on solid and granular terrain."""
__version__ = "0.1.0"

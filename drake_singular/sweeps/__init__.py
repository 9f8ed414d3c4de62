"""Built-in sweep specs (YAML); see :mod:`drake_singular.sweep` for the format."""

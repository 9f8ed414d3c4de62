"""Built-in scenario files (YAML), loaded with yaml_load_typed."""

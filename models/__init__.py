"""Package data: the URDF models and their package.xml (package://drake_singular/...)."""

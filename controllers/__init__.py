"""Controllers for the mobile operational-space-formulation project."""

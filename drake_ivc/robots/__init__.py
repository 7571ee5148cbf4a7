"""The robot: parsing a model once (loading, builder), the copies of its tree
the controller needs (tree_copy, zmp_model), its sole polygon, its bodies as
point masses, and its clearance above the ground."""

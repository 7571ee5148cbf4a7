"""The robot: parsing a model once (loading, builder; a published model as
it is: published, stance), the copies of its tree the controller needs
(tree_copy, zmp_model), its sole polygon, its bodies as point masses, its
clearance above the ground, and balanced postures (pose)."""

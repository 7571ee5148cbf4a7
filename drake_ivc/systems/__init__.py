"""The thesis's block diagram, one Drake system per block: the nominal
controller, the ZMP estimator, the invariance switch (with the corrective
controllers and the QP filter it calls), the pusher, and the fall monitor
that ends a run. diagram.py wires them with the plant."""

"""What is shown: ``reproduce`` (the HTML report of the registry's claims),
the figures, the Meshcat replays and the diagram SVG. Nothing here decides a
number: changing it never invalidates a stored result."""

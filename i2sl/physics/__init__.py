"""Physics engines behind one interface: the reduced numpy model and rigid-body references.

``interface`` (numpy only) is what the flight loop sees; ``rotorpy_backend`` is torch-based and
imported only by :func:`i2sl.physics.select.physics_factory` when ``sim.engine=rotorpy``.
"""

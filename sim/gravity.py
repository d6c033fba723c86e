"""The project's one gravity, below every room of ``sim`` (it imports nothing of the project).

``G`` is what the physics world simulates (``sim.physics.client``), what the balance estimate
and stabiliser measure the pendulum against and the LIP's default (``GaitParams.gravity``, which
a user may change for the pattern alone, as the 30 m/s² tests do).
"""

#: Gravity [m/s²]: the physics world's, and the LIP's default.
G = 9.81

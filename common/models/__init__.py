"""Networks behind one protocol (`protocol`), built only by `registry.make_model`: the MLP for vector
observations and the residual conv network for images, with their categorical value supports."""

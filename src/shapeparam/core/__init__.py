"""Core interfaces and the solver: Deformer, Energy, ShapeParameter, ShapeModel."""

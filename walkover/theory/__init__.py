"""The paper's mathematics: robot parameters, the Lagrangian model, the VCG and its propositions,
reduced dynamics and limit-cycle quantities. Everything above this layer evaluates these derivations."""

"""Pure, batched right-hand sides and the compiled fixed-step integrator."""

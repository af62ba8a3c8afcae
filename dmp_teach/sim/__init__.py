"""The simulated robot cell (MuJoCo): arm, scenarios, controller, lead-through, virtual operator."""

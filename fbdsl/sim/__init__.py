"""The pymunk simulation harness: the Koala robot driven by a compiled controller.

    from fbdsl.lang.frontend import compile_file
    from fbdsl.sim.scenario import load_scenario
    from fbdsl.sim.run import simulate

    result = simulate(compile_file("rules/koala_fb.rules"), load_scenario("static"), "c")
    result.metrics, result.to_json()

Modules: ``scenario`` (TOML worlds, shipped in ``scenarios/``), ``world`` (pymunk space,
obstacles, collisions, clearance), ``robot`` (the Koala body, drive and odometry),
``sensors`` (the IR ring from the controller's sensor table), ``events`` (insertions),
``executor`` (direct drive, mode machines; steer/speed as a one-mode watch-turn-go
machine), ``battery``, ``metrics``, ``run``, ``plot``, ``cli`` (``fbdsl simulate`` /
``fbdsl compare``).
"""

"""The farm as environments over the bus: the Gymnasium vector and single envs (farm_env), the
PettingZoo one (multiagent), observations (obs), scenarios, the field-id protocol (fields) and the
closed loop of a controller mode against the simulator (closed_loop)."""

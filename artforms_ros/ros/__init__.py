"""The ROS layer: the PRIM, hand_fk and recorder nodes beside their parameter tables, and the helpers every node shares (contract adapters, parameters, sources, diagnostics, domains)."""

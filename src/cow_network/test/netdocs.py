import copy



def small_doc():
    """AO -0D- J, two inflow segments J→B (S1) and J→C (S2), a communicating B–C, outlets."""
    return copy.deepcopy({
        "format": "cowsim.network/1", "name": "small",
        "units": {"length": "mm", "radius": "mm", "pressure": "mmHg", "youngs_modulus": "MPa"},
        "aortic_node": "AO",
        "nodes": [{"id": n, "xyz": [i, 0, 0]} for i, n in
                  enumerate(["AO", "J", "B", "C", "o1", "o2", "o3"])],
        "segments": [
            {"id": "arch", "from": "AO", "to": "J", "length": 50, "radius": 5, "model": "0d"},
            {"id": "S1", "label": "RICA", "from": "J", "to": "B", "length": 100, "radius": 2},
            {"id": "S2", "label": "LICA", "from": "J", "to": "C", "length": 100, "radius": 2},
            {"id": "X", "label": "ACoA", "from": "C", "to": "B", "length": 3, "radius": 0.7},
            {"id": "b1", "from": "B", "to": "o1", "length": 20, "radius": 1.2},
            {"id": "b2", "from": "C", "to": "o2", "length": 20, "radius": 1.2},
            {"id": "b3", "from": "C", "to": "o3", "length": 20, "radius": 1.0},
        ],
        "sources": ["RICA", "LICA"],
        "sinks": [{"node": "o1", "territory": "RMCA"}, {"node": "o2", "territory": "LMCA"},
                  {"node": "o3", "territory": "LACA"}],
    })



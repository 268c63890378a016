"""The network package's builders: from its typed options (cow_network.options) to the network,
its model and its 1D coupling — the one place that does it, for the network node, the
coordinator's validation (:func:`validate`, the registry's hook) and every study alike.

* :func:`network_source` — the network document and the path that names it (a file read, or
  a document given in memory);
* :func:`network_for` — the network a run builds: the document parsed, the variant's edits,
  then the collaterals;
* :func:`model_for` — the network model (stenoses, Eq 11) and the 1D coupling, from a
  configure command's parameters (what the node receives);
* :func:`validate` — everything the network node would refuse, checked before any node
  starts."""
from __future__ import annotations

from importlib import resources

from cow_interfaces.errors import ConfigError
from cow_network.collaterals import add_collaterals
from cow_network.conversions import outlets
from cow_network.loader import parse_network, read_document, self_contained
from cow_network.model import NetworkModel, parse_stenoses
from cow_network.options import anatomy_options, oned_options
from cow_network.variants import apply_variant

DEFAULT_NETWORK = "default_network.json"


def default_network_path() -> str:
    return str(resources.files("cow_network").joinpath("data", DEFAULT_NETWORK))


def resolve_network(name_or_path: str) -> str:
    """'default' (package data) or a file path."""
    if name_or_path in (None, "", "default"):
        return default_network_path()
    return name_or_path


def network_source(network, where="network"):
    """(document, path naming it) of ``network``: 'default', a file path, or a document given
    in memory (then named '<where>: network')."""
    if isinstance(network, dict):
        return network, f"{where}: network"
    if network is None or isinstance(network, str):
        path = resolve_network(network)
        return read_document(path), path
    raise ConfigError(f"{where}: network: must be a network document or a file path")


def network_document(network, where="network"):
    """(self-contained document, path naming it, parsed base network) of ``network`` — what a
    study reads of a scenario's network before it changes it."""
    doc, path = network_source(network, where)
    net = parse_network(doc, path)
    return self_contained(doc, net), path, net


def network_for(anatomy, path=None, where="network", base=None):
    """The (edited) network of typed anatomy options: the document (or file) parsed — or the
    parsed ``base`` given — then the variant's edits, then the collaterals (none unless
    given). ``path`` names a document in errors."""
    if base is None:
        doc, named = network_source(anatomy.network, where)
        base = parse_network(doc, path or named)
    net = apply_variant(base, anatomy.variant, f"{where}: variant")
    return add_collaterals(net, anatomy.collaterals, f"{where}: collaterals")


def model_for(p: dict, where="network"):
    """(NetworkModel, OneDCoupling or None) of a configure command's parameters: the anatomy
    keys (network, variant, stenosis, collaterals), ``network_file`` (the path naming an
    inline document) and ``oned``."""
    anatomy = anatomy_options(p, where)
    net = network_for(anatomy, p.get("network_file"), where)
    model = NetworkModel(net, parse_stenoses(anatomy.stenosis, f"{where}: stenosis"))
    oned = oned_options(p.get("oned"), where)
    coupling = None
    if oned.enabled and oned.mode == "network":
        from cow_network.network_coupling import NetworkCoupling
        coupling = NetworkCoupling(model, oned)
    elif oned.enabled:
        from cow_network.coupling import OneDCoupling
        coupling = OneDCoupling(model, oned)
    return model, coupling


def validate(params: dict, context: dict, where: str) -> dict:
    """The registry's validation hook of the network node (cow_interfaces.registry): the
    configure parameters the coordinator would send — the network document parsed once, the
    edits, collaterals and stenoses applied, the 1D options — checked before any node starts.
    Returns what the later nodes' checks and the coordinator use: the parsed base network,
    the edited one, its outlets (the CAM's beds), the self-contained document (inflow
    waveforms inline: a node elsewhere needs no file of ours) and the notes the run gives
    before it starts (the 1D segments the coupled network lumps)."""
    anatomy = anatomy_options(params, where)
    doc, path, base = network_document(anatomy.network, where)
    net = network_for(anatomy, path, where, base=base)
    NetworkModel(net, parse_stenoses(anatomy.stenosis, f"{where}: stenosis"))
    oned = oned_options(params.get("oned"), where)
    notes = []
    if oned.enabled and oned.mode == "network":
        from cow_network.oned_network import lumped_notes
        notes = lumped_notes(net, oned)
    return {"base_network": base, "network": net, "outlets": outlets(net), "document": doc,
            "network_file": path, "notes": tuple(notes)}

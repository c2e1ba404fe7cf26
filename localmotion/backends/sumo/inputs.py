"""Checking a scenario's files before SUMO starts: sumocfg contents, routes, the ego's ID."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

from localmotion.backends.sumo.errors import SumoInputError, some
from localmotion.backends.sumo.network import Reference, build_reference, load_net, missing_file
from localmotion.backends.sumo.options import sumo_options

if TYPE_CHECKING:
    from localmotion.backends.sumo.scenario import SumoScenario

ROUTE_FILES_HINT = "give SUMO XML files, e.g. a .rou.xml with vehicles or flows"
# Attributes naming a file SUMO writes (detectors' `file`, calibrators' `output`), except on
# the elements whose `file` is one SUMO reads.
WRITING_ATTRIBUTES = ("file", "output")
READ_FILE_ELEMENTS = frozenset({"rerouter", "variableSpeedSign", "include"})
OUTSIDE_HINT = "a run writes only into its output folder: remove it"
# The root elements SUMO takes in routes and additional files (a network is neither).
XML_ROOTS = {"routes_files": ("routes", "additional"), "additional_files": ("additional", "routes")}
# What the routes files define, by the namespace SUMO keeps its ids in: a person may share a
# vehicle's id (randomTrips.py numbers both from 0), two persons may not.
DEFINED = {
    "vType": "vType",
    "route": "route",
    **dict.fromkeys(("vehicle", "trip", "flow"), "vehicle"),
    **dict.fromkeys(("person", "personFlow"), "person"),
    "container": "container",
}
END_MARGIN_M = 0.5  # the reference path ends this far before the front bumper leaves the route


@dataclass(frozen=True)
class Inputs:
    """The files SUMO is started with, all checked to exist."""

    net_file: FilePath
    sumocfg: FilePath | None
    routes_files: tuple[FilePath, ...]
    additional_files: tuple[FilePath, ...]

    @property
    def files(self) -> tuple[FilePath, ...]:
        """Every file, the sumocfg first."""
        cfg = () if self.sumocfg is None else (self.sumocfg,)
        return (*cfg, self.net_file, *self.routes_files, *self.additional_files)


def _parse(path: FilePath, field: str, allowed: str) -> ET.Element:
    if not path.is_file():
        raise missing_file(field, path, allowed)
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise SumoInputError(field, str(path), f"is not valid XML ({exc})", allowed) from None


def _cfg_files(root: ET.Element, cfg: FilePath, option: str) -> tuple[FilePath, ...]:
    node = root.find(f"./input/{option}")
    if node is None:
        node = root.find(f".//{option}")
    value = "" if node is None else node.get("value", "")
    return tuple((cfg.parent / v.strip()).resolve() for v in value.split(",") if v.strip())


def _listed_inputs(scenario: SumoScenario) -> Inputs:
    """The files of `scenario` (the sumocfg parsed for its lists), not yet checked."""
    routes, additional = scenario.routes_files, scenario.additional_files
    if scenario.sumocfg is None:
        assert scenario.net_file is not None
        return Inputs(scenario.net_file, None, routes, additional)
    cfg = scenario.sumocfg
    root = _parse(cfg, "sumocfg", "give a SUMO configuration file (.sumocfg)")
    _check_cfg_writes_nothing(root, cfg)
    nets = _cfg_files(root, cfg, "net-file")
    if len(nets) != 1:
        raise SumoInputError(
            "sumocfg",
            str(cfg),
            "names no net-file",
            "add <input><net-file value='…'/></input> to it",
        )
    routes = routes or _cfg_files(root, cfg, "route-files")
    additional = additional or _cfg_files(root, cfg, "additional-files")
    return Inputs(nets[0], cfg, tuple(routes), tuple(additional))


def input_files(scenario: SumoScenario) -> tuple[FilePath, ...]:
    """Every file SUMO would read for `scenario`: sumocfg, network, routes, additional."""
    return _listed_inputs(scenario).files


def resolve_inputs(scenario: SumoScenario) -> Inputs:
    """The network, routes and additional files of `scenario`, or a `SumoInputError`."""
    inputs = _listed_inputs(scenario)
    for field, files in (
        ("routes_files", inputs.routes_files),
        ("additional_files", inputs.additional_files),
    ):
        for path in files:
            root = _parse(path, field, ROUTE_FILES_HINT)
            if root.tag not in XML_ROOTS[field]:
                raise SumoInputError(
                    field, str(path), f"is a <{root.tag}> file, not {field}", ROUTE_FILES_HINT
                )
            _check_writes_nothing(root, path, field)
    return inputs


def _check_writes_nothing(root: ET.Element, path: FilePath, field: str) -> None:
    """A `SumoInputError` for an element of a routes or additional file that makes SUMO write
    a file (a detector's `file=`, a calibrator's `output=`)."""
    for node in root.iter():
        if node.tag in READ_FILE_ELEMENTS:
            continue
        for attribute in WRITING_ATTRIBUTES:
            target = node.get(attribute)
            if target is not None:
                raise SumoInputError(
                    field,
                    str(path),
                    f"has <{node.tag} {attribute}={target!r}>, a file SUMO would write",
                    OUTSIDE_HINT,
                )


def _check_cfg_writes_nothing(root: ET.Element, cfg: FilePath) -> None:
    """A `SumoInputError` for an option of the sumocfg that makes SUMO write a file."""
    options = sumo_options()
    for node in root.iter():
        option = options.get(f"--{node.tag}")
        if option is not None and option.writes:
            raise SumoInputError(
                "sumocfg",
                str(cfg),
                f"sets <{node.tag} value={node.get('value', '')!r}>, a file SUMO would write",
                OUTSIDE_HINT,
            )


@dataclass(frozen=True)
class Prepared:
    """A scenario's files read and checked: what the backend starts SUMO with."""

    inputs: Inputs
    net: Any  # the sumolib network, junction lanes included
    reference: Reference | None  # None for a taken-over ego (its route is known at departure)


def reference_trim_m(scenario: SumoScenario) -> float:
    """How far before the route's end the reference path stops [m]."""
    return scenario.ego.bumper_ahead_m + END_MARGIN_M


def prepare(scenario: SumoScenario) -> Prepared:
    """Everything SUMO would refuse or silently change, checked without starting it: the
    files parse, the ego's ID is free (or names a vehicle of the routes), the route is
    drivable, the departure lies on the first edge at a speed its lane allows."""
    inputs = resolve_inputs(scenario)
    net = load_net(inputs.net_file, "sumocfg" if scenario.sumocfg else "net_file")
    if not scenario.adds_ego:
        check_ego_in_routes(scenario.ego_vehicle_id, inputs)
        check_route_edges(inputs, net)
        return Prepared(inputs, net, None)
    assert scenario.route_edges is not None
    check_ego_id_free(scenario.ego_vehicle_id, inputs)
    check_route_edges(inputs, net)
    trim_m = reference_trim_m(scenario)
    edges, lane = scenario.route_edges, scenario.depart_lane
    ref = build_reference(net, edges, lane, trim_m, ego=scenario.ego.turning())
    check_departure(scenario, net, ref)
    return Prepared(inputs, net, ref)


def check_departure(scenario: SumoScenario, net: Any, ref: Reference) -> None:
    """The added ego departs on its first edge, no faster than that lane allows."""
    assert scenario.route_edges is not None
    first = net.getEdge(scenario.route_edges[0]).getLane(ref.first_lane_index)
    if scenario.depart_pos_m is not None and scenario.depart_pos_m > first.getLength():
        raise SumoInputError(
            "depart_pos_m",
            scenario.depart_pos_m,
            f"is beyond the end of the first edge {scenario.route_edges[0]!r} "
            f"({first.getLength():.1f} m long on lane {first.getID()!r})",
            f"allowed: 0 to {first.getLength():.1f}",
        )
    lane_mps = first.getSpeed() * scenario.driver.speed_limit_factor
    if scenario.depart_speed_mps > lane_mps + 1e-9:
        raise SumoInputError(
            "depart_speed_mps",
            scenario.depart_speed_mps,
            f"is above what lane {first.getID()!r} allows ({lane_mps:.2f} m/s)",
            f"allowed: 0 to {lane_mps:.2f}",
        )


def _route_vehicles(inputs: Inputs) -> tuple[dict[str, float], dict[str, float]]:
    """(vehicle and trip IDs -> depart time, flow IDs -> begin time) of the routes files [s]."""
    vehicles: dict[str, float] = {}
    flows: dict[str, float] = {}
    defined: set[tuple[str, str]] = set()  # (kind, id) of what the routes define
    for path in inputs.routes_files:
        for node in ET.parse(path).getroot().iter():
            ident = node.get("id")
            if ident is None or node.tag not in DEFINED:
                continue
            kind = DEFINED[node.tag]
            if (kind, ident) in defined:
                raise SumoInputError(
                    "routes_files",
                    str(path),
                    f"defines {kind} {ident!r} twice (SUMO would stop at the second)",
                    f"give each {kind} an id of its own",
                )
            defined.add((kind, ident))
            if node.tag in ("vehicle", "trip"):
                vehicles[ident] = _time(node.get("depart", "0"))
            elif node.tag == "flow":
                flows[ident] = _time(node.get("begin", "0"))
    return vehicles, flows


def _in_flows(ego_id: str, flows: dict[str, float]) -> str | None:
    """The flow whose vehicles' IDs ('flow.N') include `ego_id`, or None."""
    match = re.fullmatch(r"(.+)\.\d+", ego_id)
    return match.group(1) if match and match.group(1) in flows else None


def check_ego_in_routes(ego_id: str, inputs: Inputs) -> float:
    """Depart time [s] of vehicle `ego_id` in the routes files, or a `SumoInputError`."""
    vehicles, flows = _route_vehicles(inputs)
    if ego_id in vehicles:
        return vehicles[ego_id]
    flow = _in_flows(ego_id, flows)
    if flow is not None:
        return flows[flow]
    where = ", ".join(str(p.name) for p in inputs.routes_files) or "no routes files"
    names = list(vehicles) + [f"{f}.0" for f in flows]
    raise SumoInputError(
        "ego_id",
        ego_id,
        f"is not a vehicle of the routes ({where})",
        f"vehicles there: {some(names)}.",
        names,
    )


def check_ego_id_free(ego_id: str, inputs: Inputs) -> None:
    """The ego to be added does not share its ID with a vehicle of the routes files, nor the
    names of its own vType and route (`ego_names`) with theirs."""
    vehicles, flows = _route_vehicles(inputs)
    where = ", ".join(str(p.name) for p in inputs.routes_files)
    if ego_id in vehicles or _in_flows(ego_id, flows) is not None:
        raise SumoInputError(
            "ego_id",
            ego_id,
            f"is already a vehicle of the routes files ({where})",
            "choose an ego_id that no routes file uses",
        )
    reserved = ego_names(ego_id)
    for path in inputs.routes_files:
        for node in ET.parse(path).getroot().iter():
            if node.get("id") == reserved and node.tag in DEFINED:
                raise SumoInputError(
                    "routes_files",
                    str(path),
                    f"defines a {node.tag} {reserved!r}, the name the ego's own takes",
                    "rename it, or choose another ego_id",
                )


def ego_names(ego_id: str) -> str:
    """The id of the vType and route the backend adds for an ego `ego_id`."""
    return f"{ego_id}@localmotion"


def check_route_edges(inputs: Inputs, net: Any) -> None:
    """Every edge the routes files name (routes' `edges`, trips' and flows' `from`, `to` and
    `via`) is an edge of the network."""
    for path in inputs.routes_files:
        for node in ET.parse(path).getroot().iter():
            names = [*node.get("edges", "").split(), *node.get("via", "").split()]
            names += [node.get("from", ""), node.get("to", "")]
            for edge in filter(None, names):
                if not net.hasEdge(edge):
                    raise SumoInputError(
                        "routes_files",
                        str(path),
                        f"names edge {edge!r} (in <{node.tag} id={node.get('id')!r}>), which "
                        f"the network {inputs.net_file.name} does not have",
                        "use the network's edge ids",
                    )


def _time(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return 0.0  # 'now', 'triggered', or a clock time: treat as the start

"""Checking a scenario's files before SUMO starts: sumocfg contents, routes, the ego's ID."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path as FilePath
from typing import TYPE_CHECKING, Any

from localmotion.backends.sumo.errors import SumoInputError, some
from localmotion.backends.sumo.network import Reference, build_reference, load_net

if TYPE_CHECKING:
    from localmotion.backends.sumo.scenario import SumoScenario

ROUTE_FILES_HINT = "give SUMO XML files, e.g. a .rou.xml with vehicles or flows"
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
        raise SumoInputError(field, str(path), "does not exist", allowed)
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
            _parse(path, field, ROUTE_FILES_HINT)
    return inputs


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
        return Prepared(inputs, net, None)
    assert scenario.route_edges is not None
    check_ego_id_free(scenario.ego_vehicle_id, inputs)
    ref = build_reference(
        net, scenario.route_edges, scenario.depart_lane, reference_trim_m(scenario)
    )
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
    for path in inputs.routes_files:
        for node in ET.parse(path).getroot().iter():
            ident = node.get("id")
            if ident is None:
                continue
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
    """The ego to be added does not share its ID with a vehicle of the routes files."""
    vehicles, flows = _route_vehicles(inputs)
    if ego_id in vehicles or _in_flows(ego_id, flows) is not None:
        where = ", ".join(str(p.name) for p in inputs.routes_files)
        raise SumoInputError(
            "ego_id",
            ego_id,
            f"is already a vehicle of the routes files ({where})",
            "choose an ego_id that no routes file uses",
        )


def _time(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        return 0.0  # 'now', 'triggered', or a clock time: treat as the start

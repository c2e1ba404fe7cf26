#!/usr/bin/env bash
# Builds town.net.xml and town.rou.xml for town.yaml with the tools the sumo extra installs.
set -euo pipefail
cd "$(dirname "$0")"
SUMO_HOME=$(python3 -c "import sumo; print(sumo.SUMO_HOME)")
$SUMO_HOME/bin/netgenerate --grid --grid.number 3 --grid.length 100 \
    --default.lanenumber 2 -o town.net.xml
python3 $SUMO_HOME/tools/randomTrips.py -n town.net.xml -r town.rou.xml \
    --seed 42 --end 120 --period 3

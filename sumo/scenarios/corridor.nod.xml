<?xml version="1.0" encoding="UTF-8"?>
<!-- The paper's Mcity test corridor (see corridor/scenarios/mcity-corridor.toml, same local
     metres: x east, y north). The location element geo-references it: a
     transverse Mercator projection centred near Mcity, Ann Arbor, so that
     local (0, 0) is 42.2995 N, 83.6985 W. With
     offset.disable-normalization netconvert keeps these coordinates as they
     are, so SUMO's metres are the corridor's metres. -->
<nodes>
    <location netOffset="0.00,0.00" convBoundary="-203.90,-380.91,1099.68,143.36"
              origBoundary="-83.7010,42.2960,-83.6850,42.3010"
              projParameter="+proj=tmerc +lat_0=42.2995 +lon_0=-83.6985 +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"/>
    <!-- test route: on-ramp start, merge with the highway (250 m) -->
    <node id="ramp_start" x="0.00" y="0.00" type="priority"/>
    <node id="highway_start" x="-203.90" y="143.36" type="priority"/>
    <node id="merge" x="196.10" y="143.36" type="priority"/>
    <!-- speed reduction zone 800-925 m, then the highway leaves east -->
    <node id="srz_start" x="746.10" y="143.36" type="priority"/>
    <node id="diverge" x="871.10" y="143.36" type="priority"/>
    <node id="highway_end" x="971.10" y="143.36" type="priority"/>
    <!-- roundabout: entry at 1250 m against the circulating stream, exit at 1270 m -->
    <node id="roundabout_entry" x="911.10" y="-158.81" type="priority"/>
    <node id="circulating_start" x="1099.68" y="-138.81" type="priority"/>
    <node id="roundabout_exit" x="920.29" y="-175.64" type="priority"/>
    <node id="circulating_end" x="975.79" y="-160.35" type="priority"/>
    <node id="route_end" x="1022.35" y="-380.91" type="priority"/>
</nodes>

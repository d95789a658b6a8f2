<?xml version="1.0" encoding="UTF-8"?>
<!-- Traffic of the paper's corridor (veh/h/lane from the paper's table):
     main (test) route 500, highway 800 (so the speed reduction zone carries
     1300), roundabout circulating 700. Random (Poisson-like) departures:
     `probability` is the chance of a departure per second. Every stream is
     half human drivers (Wiedemann 99, the paper's VISSIM baseline) and half
     CAVs (vType "cav", speed set by vrbridge's controller inside control
     zones). The real car is added by vrbridge as vType "ego" on route "main". -->
<routes>
    <vType id="human" length="4.3" width="1.8" minGap="2.0" accel="1.5" decel="3.0" emergencyDecel="8.0"
           carFollowModel="W99" cc1="1.3" cc2="4.0" cc3="-12.0" cc4="-0.25" cc5="0.35" cc6="6.0" cc7="0.25" cc8="2.0" cc9="1.5"
           speedFactor="1.0" speedDev="0.05" probability="0.5"/>
    <vType id="cav" length="4.3" width="1.8" minGap="2.0" accel="1.5" decel="3.0" emergencyDecel="8.0"
           carFollowModel="IDM" tau="1.2" speedDev="0" color="0,0,1" probability="0.5"/>
    <vType id="ego" length="4.31" width="1.79" minGap="2.0" accel="1.5" decel="3.0" emergencyDecel="8.0"
           speedDev="0" color="1,0,0"/>
    <vTypeDistribution id="mixed" vTypes="human cav"/>
    <route id="main" edges="ramp shared srz approach roundabout exit"/>
    <route id="highway" edges="highway_in shared srz highway_out"/>
    <route id="circulating" edges="circulating_in roundabout circulating_out"/>
    <flow id="main" type="mixed" route="main" begin="0" end="3600" probability="0.1389" departSpeed="desired" departLane="best"/>
    <flow id="highway" type="mixed" route="highway" begin="0" end="3600" probability="0.2222" departSpeed="desired" departLane="best"/>
    <flow id="circulating" type="mixed" route="circulating" begin="0" end="3600" probability="0.1944" departSpeed="desired" departLane="best"/>
</routes>

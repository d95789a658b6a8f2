<?xml version="1.0" encoding="UTF-8"?>
<!-- Single-lane edges of the corridor. Speeds: 40 mph = 17.88 m/s (on-ramp,
     highway), 18.6 mph = 8.315 m/s (speed reduction zone), 25 mph =
     11.176 m/s (roundabout and its approach). The ramp and the route's
     roundabout approach have the lower priority, so their drivers yield. -->
<edges>
    <edge id="ramp" from="ramp_start" to="merge" numLanes="1" speed="17.88" priority="1"
          shape="0.00,0.00 106.07,106.07 114.26,113.57 123.07,120.33 132.44,126.30 142.29,131.43 152.55,135.68 163.14,139.02 173.99,141.42 185.00,142.87 196.10,143.36"/>
    <edge id="highway_in" from="highway_start" to="merge" numLanes="1" speed="17.88" priority="3"/>
    <edge id="shared" from="merge" to="srz_start" numLanes="1" speed="17.88" priority="3"/>
    <edge id="srz" from="srz_start" to="diverge" numLanes="1" speed="8.315" priority="3"/>
    <edge id="highway_out" from="diverge" to="highway_end" numLanes="1" speed="17.88" priority="3"/>
    <edge id="approach" from="diverge" to="roundabout_entry" numLanes="1" speed="11.176" priority="1"
          shape="871.10,143.36 874.58,143.21 878.04,142.75 881.45,142.00 884.78,140.95 888.00,139.61 891.10,138.00 894.04,136.12 896.81,134.00 899.38,131.64 901.74,129.07 903.86,126.30 905.74,123.36 907.35,120.26 908.69,117.04 909.73,113.71 910.49,110.30 910.95,106.84 911.10,103.36 911.10,-158.81"/>
    <edge id="circulating_in" from="circulating_start" to="roundabout_entry" numLanes="1" speed="11.176" priority="3"
          shape="1099.68,-138.81 931.10,-138.81 929.01,-138.92 926.94,-139.25 924.92,-139.79 922.96,-140.54 921.10,-141.49 919.34,-142.63 917.72,-143.95 916.23,-145.43 914.92,-147.05 913.78,-148.81 912.83,-150.68 912.08,-152.63 911.53,-154.65 911.21,-156.72 911.10,-158.81"/>
    <edge id="roundabout" from="roundabout_entry" to="roundabout_exit" numLanes="1" speed="11.176" priority="3"
          shape="911.10,-158.81 911.12,-159.81 911.20,-160.81 911.32,-161.80 911.50,-162.78 911.72,-163.76 911.99,-164.72 912.31,-165.67 912.68,-166.60 913.09,-167.51 913.55,-168.40 914.05,-169.26 914.59,-170.10 915.18,-170.91 915.80,-171.69 916.46,-172.44 917.16,-173.16 917.90,-173.84 918.67,-174.48 919.46,-175.08 920.29,-175.64"/>
    <edge id="circulating_out" from="roundabout_exit" to="circulating_end" numLanes="1" speed="11.176" priority="3"
          shape="920.29,-175.64 922.03,-176.63 923.85,-177.45 925.75,-178.08 927.70,-178.52 929.68,-178.76 931.68,-178.80 933.67,-178.64 935.64,-178.29 937.56,-177.74 939.42,-177.00 975.79,-160.35"/>
    <edge id="exit" from="roundabout_exit" to="route_end" numLanes="1" speed="11.176" priority="1"
          shape="920.29,-175.64 922.25,-177.01 924.10,-178.54 925.81,-180.20 927.39,-182.00 928.82,-183.92 930.10,-185.94 931.21,-188.06 1022.35,-380.91"/>
</edges>

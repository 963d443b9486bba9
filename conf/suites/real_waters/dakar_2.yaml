# Port of Dakar and Goree, Senegal
# made by: python -m usv_torchrl.scenario from-chart --bbox -17.4293 14.666 -17.4107 14.684 --start=-17.41998,14.6693 --goal=-17.42709,14.67369 --safety-radius 2 --name dakar_2
# land: OpenStreetMap land polygons (roaring-landmask 0.11.0); OpenStreetMap contributors, ODbL
name: dakar_2
size: [2003.51, 1991.6200000000001]
start: [1003.894, 365.151]
goal: [238.043, 850.865]
goal_radius: 0.5
safety_radius: 2.0
obstacles:
- polygon: [[521.985, 740.08], [714.005, 703.185], [832.531, 1041.521], [997.41, 1164.52], [897.956, 1003.903], [809.673, 449.179], [0.0, 86.442], [0.0, 900.731], [30.902, 892.699], [167.478, 1280.435], [305.972, 1230.015], [160.534, 810.191], [347.092, 774.687], [458.116, 1089.929], [622.527, 1033.327]]
- polygon: [[0.0, 1389.633], [55.405, 1516.298], [0.0, 1355.281]]
- polygon: [[1014.968, 1991.62], [1013.117, 1864.786], [944.31, 1413.283], [971.378, 1930.442], [892.084, 1991.62]]
- polygon: [[843.17, 1991.62], [788.625, 1793.024], [814.408, 1991.62]]
- polygon: [[395.005, 1941.955], [369.212, 1991.62], [585.49, 1991.62], [549.749, 1887.1]]
source:
  crs: +proj=tmerc +lat_0=14.666 +lon_0=-17.4293 +k=1 +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs
  bbox: [-17.4293, 14.666, -17.4107, 14.684]
  data: OpenStreetMap land polygons (roaring-landmask 0.11.0)
  licence: OpenStreetMap contributors, ODbL
  simplify_tolerance: 1.0

# Guanabara Bay entrance at Sugarloaf, Rio de Janeiro, Brazil
# made by: python -m usv_torchrl.scenario from-chart --bbox -43.1698 -22.944 -43.1502 -22.926 --start=-43.15398,-22.94359 --goal=-43.1633,-22.93958 --safety-radius 2 --name rio_2
# land: OpenStreetMap land polygons (roaring-landmask 0.11.0); OpenStreetMap contributors, ODbL
name: rio_2
size: [2010.269, 1993.375]
start: [1622.58, 45.317]
goal: [666.693, 489.47]
goal_radius: 0.5
safety_radius: 2.0
obstacles:
- polygon: [[1873.117, 549.591], [1782.502, 505.493], [1918.792, 401.388], [1894.167, 332.587], [1787.178, 233.02], [1564.804, 232.878], [1417.634, 48.871], [1429.908, 0.0], [761.035, 0.0], [797.588, 53.789], [1200.854, 59.2], [1238.557, 310.418], [1666.589, 588.331], [1811.068, 595.025]]
- polygon: [[114.99, 572.509], [0.0, 451.363], [0.0, 889.213], [100.96, 828.968]]
- polygon: [[0.0, 1937.813], [0.0, 1993.375], [18.16, 1993.375], [8.801, 1971.637]]
source:
  crs: +proj=tmerc +lat_0=-22.944 +lon_0=-43.1698 +k=1 +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs
  bbox: [-43.1698, -22.944, -43.1502, -22.926]
  data: OpenStreetMap land polygons (roaring-landmask 0.11.0)
  licence: OpenStreetMap contributors, ODbL
  simplify_tolerance: 1.0

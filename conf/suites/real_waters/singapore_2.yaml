# Keppel Harbour and Sentosa, Singapore
# made by: python -m usv_torchrl.scenario from-chart --bbox 103.823 1.25 103.841 1.268 --start=103.83258,1.26464 --goal=103.82953,1.25594 --safety-radius 2 --name singapore_2
# land: OpenStreetMap land polygons (roaring-landmask 0.11.0); OpenStreetMap contributors, ODbL
name: singapore_2
size: [2003.277, 1990.346]
start: [1066.183, 1618.817]
goal: [726.743, 656.815]
goal_radius: 0.5
safety_radius: 2.0
obstacles:
- polygon: [[2003.277, 0.0], [0.0, 0.0], [0.0, 787.637], [464.27, 511.707], [1019.054, 519.449], [1449.881, 352.306], [1701.292, 452.543], [2003.277, 415.748]]
- polygon: [[986.311, 795.41], [899.714, 823.032], [721.145, 722.574], [378.351, 865.746], [131.904, 1116.474], [830.899, 1507.855], [1461.739, 1530.271], [2003.277, 1027.391], [2003.277, 789.161], [1489.178, 528.562], [918.868, 715.221]]
- polygon: [[1015.922, 1925.098], [153.74, 1443.764], [0.0, 1443.967], [0.0, 1990.346], [2003.277, 1990.346], [2003.277, 1789.368], [1829.981, 1950.501]]
source:
  crs: +proj=tmerc +lat_0=1.25 +lon_0=103.823 +k=1 +x_0=0 +y_0=0 +datum=WGS84 +units=m +no_defs
  bbox: [103.823, 1.25, 103.841, 1.268]
  data: OpenStreetMap land polygons (roaring-landmask 0.11.0)
  licence: OpenStreetMap contributors, ODbL
  simplify_tolerance: 1.0

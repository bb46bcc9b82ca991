from cadforge import Parameters, Part

params = Parameters()
params.add('length', 80.0, min=50.0, max=120.0, semantic_type='length')
params.add('width', 50.0, min=30.0, max=80.0, semantic_type='width')
params.add('thickness', 6.0, min=4.0, max=10.0, semantic_type='thickness')
params.add('corner_radius', 5.0, min=2.0, max=8.0, semantic_type='radius')
params.add('hole_diameter', 5.5, min=3.0, max=8.0, semantic_type='diameter')
params.add('edge_margin', 10.0, min=8.0, max=14.0, semantic_type='offset')

part = Part('mounting_plate', params=params, category='plate', units='mm', seed=0)
plate = part.plate(length=params['length'], width=params['width'], thickness=params['thickness'])
rounded = part.fillet(target=plate, edges=plate.edges('|Z'), radius=params['corner_radius'], label='corner_round')
holes = part.hole_grid(target=rounded, face=rounded.top_face(), diameter=params['hole_diameter'], columns=2, rows=2, column_spacing=params['length'] - 2 * params['edge_margin'], row_spacing=params['width'] - 2 * params['edge_margin'])  # noqa: E501  (canonical form: one call a line)

params = Parameters()
params.add('corner_radius', 5.0, min=2.0, max=8.0, semantic_type='corner_radius')
params.add('edge_break', 0.6, min=0.3, max=1.2, semantic_type='chamfer_distance')
params.add('hole_offset_x', 30.0, min=18.0, max=48.0, expression='length * 0.375', semantic_type='hole_offset')
params.add('hole_offset_y', 17.5, min=10.5, max=28.0, expression='width * 0.35', semantic_type='hole_offset')
params.add('hole_radius', 2.75, min=1.5, max=4.0, semantic_type='hole_radius')
params.add('length', 80.0, min=48.0, max=128.0, semantic_type='overall_length')
params.add('thickness', 6.0, min=4.0, max=10.0, semantic_type='thickness')
params.add('width', 50.0, min=30.0, max=80.0, semantic_type='overall_width')

part = Part('mounting_plate', category='mounting_plate', parameters=params, seed=0, sample_id='mounting_plate', units='mm')
plate = part.plate(name='base_plate', width=params['length'], height=params['width'], thickness=params['thickness'], semantic_type='base_plate')
fillet = part.fillet(name='rounded_corners', target=plate.vertical_edges(), radius=params['corner_radius'], semantic_type='corner_round')
holes = part.hole_pattern(name='corner_holes', target=fillet.top_face(), radius=params['hole_radius'], depth='through', positions=[[params['hole_offset_x'], params['hole_offset_y']], [-params['hole_offset_x'], params['hole_offset_y']], [-params['hole_offset_x'], -params['hole_offset_y']], [params['hole_offset_x'], -params['hole_offset_y']]], semantic_type='mounting_hole')
chamfer = part.chamfer(name='top_edge_break', target=holes.top_outer_edges(), distance=params['edge_break'], semantic_type='outer_chamfer')

__all__ = ['part']

params = Parameters()
params.add('bore_radius', 2.5, min=1.0, max=5.0, semantic_type='hole_radius')
params.add('edge_break', 0.6, min=0.2, max=1.5, semantic_type='chamfer_distance')
params.add('hole_inset', 9.0, min=5.0, max=20.0, expression='plate_length * 0.15', semantic_type='hole_spacing')
params.add('plate_length', 60.0, min=30.0, max=120.0, semantic_type='overall_length')
params.add('plate_thickness', 5.0, min=2.0, max=12.0, semantic_type='thickness')
params.add('plate_width', 40.0, min=20.0, max=80.0, semantic_type='overall_width')

part = Part('sample_0000042', category='demo_plate', parameters=params, seed=42, sample_id='sample_0000042', units='mm')
plate = part.plate(name='base', width=params['plate_length'], height=params['plate_width'], thickness=params['plate_thickness'], semantic_type='base_plate')
holes = part.hole_pattern(name='corner_holes', target=plate.top_face(), radius=params['bore_radius'], depth='through', positions=[[params['hole_inset'], 0.0], [-params['hole_inset'], 0.0]], semantic_type='mounting_hole')
chamfer = part.chamfer(name='outer_break', target=holes.top_outer_edges(), distance=params['edge_break'], semantic_type='outer_chamfer')

__all__ = ['part']

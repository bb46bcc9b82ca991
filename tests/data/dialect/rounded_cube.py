params = Parameters()
params.add('cube_half', 15.0, min=7.5, max=30.0, expression='cube_size * 0.5', semantic_type='half_size')
params.add('cube_size', 30.0, min=15.0, max=60.0, semantic_type='overall_size')
params.add('round_radius', 20.4, min=10.2, max=40.8, expression='cube_size * 0.68', semantic_type='sphere_radius')
params.add('wall_thickness', 2.0, min=1.0, max=4.0, semantic_type='wall_thickness')

part = Part('sample_0000104', category='rounded_cube', parameters=params, seed=104, sample_id='sample_0000104', units='mm')
box = part.box(name='cube', length=params['cube_size'], width=params['cube_size'], height=params['cube_size'], semantic_type='cube_body')
sphere = part.sphere(name='rounding_sphere', radius=params['round_radius'], semantic_type='intersect_tool')
moved = part.translate(name='sphere_center', target=sphere, offset=[0.0, 0.0, params['cube_half']], semantic_type='tool_placement')
intersect = part.boolean_intersect(name='rounded_body', target=box, tool=moved, semantic_type='rounded_cube')
shell = part.shell(name='hollow', target=intersect, thickness=params['wall_thickness'], faces_to_remove=[0], semantic_type='hollow_body')

__all__ = ['part']
